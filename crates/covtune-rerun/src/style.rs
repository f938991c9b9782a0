//! Colours, so the legend and the 2-D view agree.

use rerun::Color;

// Colours, so the legend and the 2-D view agree.
pub(crate) const fn rgb(r: u8, g: u8, b: u8) -> Color {
    Color(rerun::Rgba32::from_rgb(r, g, b))
}

pub(crate) const TARGET: Color = rgb(150, 150, 150);

pub(crate) const COMMANDED: Color = rgb(230, 120, 30);

pub(crate) const MEASURED: Color = rgb(40, 110, 220);

pub(crate) const LONG: Color = rgb(220, 60, 60);

pub(crate) const LAT: Color = rgb(50, 160, 60);

pub(crate) const ANG: Color = rgb(60, 90, 220);

pub(crate) const ROBOT: Color = rgb(40, 110, 220);

pub(crate) const TOOL: Color = rgb(120, 200, 255);

pub(crate) const PLAN: Color = rgb(160, 160, 160);

pub(crate) const TRAIL: Color = rgb(20, 60, 160);

/// Width of the centreline trail \[UI points, as a negative radius\]: a thin line over the
/// swath, so that the swath (the floor covered) shows around it; its own entity, so it can be
/// hidden in the viewer.
pub const TRAIL_RADIUS_POINTS: f32 = -0.5;

/// The swath: translucent, so an overlap shows darker and a missed strip shows the map.
pub(crate) const SWATH: Color = Color(rerun::Rgba32::from_unmultiplied_rgba(60, 140, 255, 70));

/// Draw order of the swath: above the map image, below the plan, trail and robot.
pub(crate) const SWATH_DRAW_ORDER: f32 = 5.0;

/// Entity of the swath drawn as one image ([`MapHistory::Latest`](crate::MapHistory::Latest)).
pub const SWATH_IMAGE: &str = "world/swath";

pub(crate) const CARROT: Color = rgb(255, 140, 0);

pub(crate) const CONTROL_POINT: Color = rgb(50, 170, 50);

pub(crate) const GOAL_POINT: Color = rgb(220, 40, 40);

pub(crate) const FEEDBACK: Color = rgb(160, 60, 200);

pub(crate) const SECTION: Color = rgb(200, 170, 0);
