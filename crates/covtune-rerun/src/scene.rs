//! What does not change during a run: the map, the plan, the robot outline, plot styles.

use std::sync::PoisonError;

use covtune_core::geom::Pose2;
use covtune_core::map::OccupancyGrid;
use covtune_core::setup::Setup;
use covtune_core::track::ControllerKind;
use rerun::{Arrows2D, Image, LineStrips2D, Points2D, SeriesLines, Transform3D};

use crate::style::{
    CARROT, CONTROL_POINT, FEEDBACK, GOAL_POINT, PLAN, ROBOT, SECTION, SWATH_IMAGE, TOOL,
};
use crate::ticks::SERIES;
use crate::{
    Layout, MapHistory, PlotScales, PlotWindow, RecordError, Recorder, SwathRaster, is_compared, xy,
};

/// Segments of the polygons that draw the footprint and tool circles.
pub(crate) const CIRCLE_SEGMENTS: usize = 48;

/// What the recording needs about the run's setting, beyond the trace.
#[derive(Clone, Debug)]
pub struct SceneInfo<'a> {
    /// The map the run drove on.
    pub map: &'a OccupancyGrid,
    /// The planned coverage path, in the map frame [m, m, rad].
    pub plan: &'a [Pose2],
    /// Radius of the robot's footprint \[m\]. Typical 0.2..0.5.
    pub robot_radius: f64,
    /// Radius of the coverage tool \[m\]. Typical 0.1..0.5.
    pub tool_radius: f64,
    /// Distance of the control point ahead of base_link \[m\]. Typical 0..0.5.
    pub l: f64,
    /// The preset the run starts with, as TOML, for [`SETTINGS_PRESET`](crate::SETTINGS_PRESET); `None` logs none.
    pub preset_toml: Option<String>,
    /// The run's controller: its plots make the layout ([`Layout`]).
    pub controller: ControllerKind,
    /// The scales of the run's plots, from its set speeds.
    pub scales: PlotScales,
    /// How much history the run's plots show.
    pub window: PlotWindow,
}

impl<'a> SceneInfo<'a> {
    /// The scene of a run set up from a preset.
    pub fn of(setup: &'a Setup) -> Self {
        let planner = &setup.preset.settings.planner;
        Self {
            map: &setup.map,
            plan: &setup.path,
            robot_radius: planner.robot_radius,
            tool_radius: planner.tool_radius,
            l: setup.scenario.run.controller.pid.l,
            preset_toml: Some(setup.preset.to_toml()),
            controller: setup.scenario.run.controller.kind,
            scales: PlotScales::of(&setup.scenario, planner.robot_radius),
            window: PlotWindow::default(),
        }
    }

    /// The scene with its plots showing `window`.
    pub fn with_window(self, window: PlotWindow) -> Self {
        Self { window, ..self }
    }

    /// The layout a recording of this run opens with ([`Layout::new`]).
    pub fn layout(&self) -> Layout {
        Layout::new(self.controller, Some(self.map), self.scales, self.window)
    }
}

impl Recorder {
    /// Logs what does not change during a run: the y-up flip on `world`, the map, the planned
    /// path, the robot's outline and the styles of every plot.
    pub fn log_scene(&self, scene: &SceneInfo) -> Result<(), RecordError> {
        // Rerun's 2-D view has y down; flip once so the map frame shows y up (module docs).
        self.static_("world", &Transform3D::from_scale([1.0, -1.0, 1.0]))?;
        {
            let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
            // A comparison's runs have their trails in their colours and no swath each.
            let own = self.run.is_none();
            let raster = self.history == MapHistory::Latest;
            state.swath_radius = (own && !raster).then_some(scene.tool_radius as f32);
            state.swath_raster =
                (own && raster).then(|| SwathRaster::new(scene.map, scene.tool_radius));
            if let Some(raster) = &state.swath_raster {
                // Placed like the map: pixel row r is raster row r, from the bottom.
                let [x, y] = raster.origin().map(|v| v as f32);
                let cell = raster.cell_m() as f32;
                self.static_(
                    SWATH_IMAGE,
                    &Transform3D::from_translation_scale([x, y, 0.0], [cell, cell, 1.0]),
                )?;
            }
        }
        if let Some(toml) = &scene.preset_toml {
            self.log_settings(toml)?;
        }
        self.log_map(scene.map)?;

        let plan: Vec<[f32; 2]> = scene.plan.iter().map(|p| xy(p.x, p.y)).collect();
        self.static_(
            "world/plan/path",
            &LineStrips2D::new([plan.clone()])
                .with_colors([PLAN])
                .with_radii([-1.0]),
        )?;
        let headings: Vec<[f32; 2]> = scene
            .plan
            .iter()
            .map(|p| xy(0.1 * p.yaw.cos(), 0.1 * p.yaw.sin()))
            .collect();
        self.static_(
            "world/plan/poses",
            &Points2D::new(plan.clone())
                .with_colors([PLAN])
                .with_radii([-2.0]),
        )?;
        self.static_(
            "world/plan/headings",
            &Arrows2D::from_vectors(headings)
                .with_origins(plan)
                .with_colors([PLAN])
                .with_radii([-0.75]),
        )?;

        // The robot's outline, in the robot frame; `world/robot` carries the pose.
        let r = scene.robot_radius;
        self.static_(
            "world/robot/footprint",
            &LineStrips2D::new([circle(r)])
                .with_colors([ROBOT])
                .with_radii([-1.5]),
        )?;
        self.static_(
            "world/robot/tool",
            &LineStrips2D::new([circle(scene.tool_radius)])
                .with_colors([TOOL])
                .with_radii([-1.0]),
        )?;
        self.static_(
            "world/robot/heading",
            &Arrows2D::from_vectors([xy(r.max(scene.l).max(0.1), 0.0)])
                .with_origins([[0.0, 0.0]])
                .with_colors([ROBOT])
                .with_radii([-1.5]),
        )?;

        // Styles of the per-tick entities; their positions come per tick. Negative radii are
        // in UI points, so lines and markers stay visible at any zoom of any map size.
        let point_style = [
            ("world/carrot", CARROT, -5.0),
            ("world/control_point", CONTROL_POINT, -4.0),
            ("world/goal_point", GOAL_POINT, -4.0),
            ("world/pose_feedback", FEEDBACK, -3.0),
        ];
        for (path, color, radius) in point_style {
            self.static_(
                path,
                &Points2D::update_fields()
                    .with_colors([color])
                    .with_radii([radius]),
            )?;
        }
        self.static_(
            "world/carrot/heading",
            &Arrows2D::update_fields()
                .with_colors([CARROT])
                .with_radii([-1.5]),
        )?;
        self.static_(
            "world/sections/current",
            &LineStrips2D::update_fields()
                .with_colors([SECTION])
                .with_radii([-2.0]),
        )?;
        self.log_mppi_styles()?;

        for &(path, name, color, _) in SERIES {
            // One of several runs: the series compared across runs take the run's colour.
            let (name, color) = match &self.run {
                Some((run, colour)) if is_compared(path) => (format!("{run} {name}"), *colour),
                _ => (name.to_owned(), color),
            };
            self.static_(
                path,
                &SeriesLines::new()
                    .with_names([name])
                    .with_colors([color])
                    .with_widths([1.5]),
            )?;
        }
        Ok(())
    }

    /// Logs the map as a grey image placed on the world by a static transform.
    pub(crate) fn log_map(&self, map: &OccupancyGrid) -> Result<(), RecordError> {
        // Pixel row r of the image is map row r: row 0 (bottom) lands at the lowest y.
        let pixels: Vec<u8> = map.data.iter().map(|&v| grey(v)).collect();
        let res = map.resolution as f32;
        self.static_(
            "world/map",
            &Transform3D::from_translation_scale(
                [map.origin_x as f32, map.origin_y as f32, 0.0],
                [res, res, 1.0],
            ),
        )?;
        self.static_(
            "world/map",
            &Image::from_l8(pixels, [map.width as u32, map.height as u32]).with_draw_order(-10.0),
        )
    }
}

/// A closed polygon approximating a circle of `radius` \[m\] about the origin.
pub(crate) fn circle(radius: f64) -> Vec<[f32; 2]> {
    (0..=CIRCLE_SEGMENTS)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / CIRCLE_SEGMENTS as f64;
            xy(radius * a.cos(), radius * a.sin())
        })
        .collect()
}

/// Grey level of an occupancy value: free white, occupied black, unknown mid-grey, values in
/// between (map_server's `scale` mode) shaded linearly.
pub(crate) fn grey(value: i8) -> u8 {
    if value < 0 {
        128
    } else {
        let occupancy = i32::from(value.min(100));
        (255 - occupancy * 255 / 100) as u8
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn occupancy_values_map_to_grey_levels() {
        assert_eq!(grey(0), 255);
        assert_eq!(grey(100), 0);
        assert_eq!(grey(-1), 128);
        assert_eq!(grey(50), 128);
        assert_eq!(grey(127), 0);
    }
}
