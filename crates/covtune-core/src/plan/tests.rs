use super::*;
use crate::map::{FREE, OCCUPIED, UNKNOWN};

fn room(width: usize, height: usize, resolution: f64) -> OccupancyGrid {
    OccupancyGrid {
        width,
        height,
        resolution,
        origin_x: 0.0,
        origin_y: 0.0,
        data: vec![FREE; width * height],
    }
}

fn cfg(tool: f64, robot: f64, x: f64, y: f64) -> PlannerConfig {
    PlannerConfig {
        tool_radius: tool,
        robot_radius: robot,
        start: Pose2::new(x, y, 0.0),
        ..PlannerConfig::default()
    }
}

#[test]
fn tool_015_at_005_gives_030_tiles() {
    let p = plan(&room(30, 30, 0.05), &cfg(0.15, 0.15, 0.1, 0.1)).expect("plan");
    // FCPP computes the tile size in f32: 6 * 0.05f is 0.3f.
    assert_eq!(p.grid.tile_size, f64::from(0.3f32));
    assert_eq!((p.grid.cols, p.grid.rows), (5, 5));
    assert_eq!(p.stats.visited_tiles, 25);
}

#[test]
fn tool_larger_than_robot_does_not_ignore_obstacles() {
    // FCPP issue #58: tool 0.18 / robot 0.15 at 0.05 m/px ignored every obstacle.
    let mut m = room(42, 42, 0.05);
    for y in 0..42 {
        m.data[y * 42 + 17] = OCCUPIED; // a wall through tile column 2 (px 14..21)
    }
    let p = plan(&m, &cfg(0.18, 0.15, 0.1, 0.1)).expect("plan");
    assert_eq!(p.grid.cols, 6);
    for iy in 0..p.grid.rows {
        assert!(p.grid.is_blocked(2, iy));
    }
    assert!(p.cells.iter().all(|&(x, _)| x < 2));
    assert!(p.stats.resigned);
    assert_eq!(p.stats.reachable_tiles, 12);
}

#[test]
fn unknown_policy_decides_whether_unknown_blocks() {
    let mut m = room(20, 10, 0.05);
    for y in 0..10 {
        for x in 10..20 {
            m.data[y * 20 + x] = UNKNOWN;
        }
    }
    let free = plan(&m, &cfg(0.125, 0.125, 0.1, 0.1)).expect("plan");
    assert_eq!(free.stats.free_tiles, 8);
    let blocked = plan(
        &m,
        &PlannerConfig {
            unknown_is_free: false,
            ..cfg(0.125, 0.125, 0.1, 0.1)
        },
    )
    .expect("plan");
    assert_eq!(blocked.stats.free_tiles, 4);
    assert_eq!(blocked.stats.visited_tiles, 4);
}

#[test]
fn plan_starts_with_fcpp_prefix_and_ends_on_a_tile_centre() {
    let p = plan(&room(20, 20, 0.05), &cfg(0.25, 0.25, 0.0, 0.0)).expect("plan");
    // 0.5 m tiles; start at the corner of tile (0, 0), whose centre is (0.25, 0.25).
    let yaw = 0.25f64.atan2(0.25);
    assert_eq!(p.poses[0], Pose2::new(0.0, 0.0, 0.0));
    assert_eq!(p.poses[1], Pose2::new(0.0, 0.0, yaw));
    assert_eq!(p.poses[2], Pose2::new(0.25, 0.25, yaw));
    // The spiral goes +y first.
    let up = f64::from((std::f64::consts::PI / 2.0) as f32);
    assert_eq!(p.poses[3], Pose2::new(0.25, 0.25, up));
    assert_eq!(p.cells.len(), 4);
}

#[test]
fn drop_duplicates_removes_the_corner_pair_repeat() {
    let m = room(20, 20, 0.05);
    let keep = plan(&m, &cfg(0.25, 0.25, 0.0, 0.0)).expect("plan");
    let drop = plan(
        &m,
        &PlannerConfig {
            drop_duplicates: true,
            ..cfg(0.25, 0.25, 0.0, 0.0)
        },
    )
    .expect("plan");
    assert_eq!(drop.poses.len(), keep.poses.len() - 1);
    assert!(drop.poses.windows(2).all(|w| w[0] != w[1]));
}

#[test]
fn start_outside_the_map_is_an_error() {
    let e = plan(&room(10, 10, 0.05), &cfg(0.1, 0.1, 0.6, 0.1)).unwrap_err();
    assert!(matches!(e, PlanError::StartOutsideMap { .. }), "{e}");
    assert!(e.to_string().contains("0.6"), "{e}");
}

#[test]
fn start_in_a_blocked_tile_names_the_tile() {
    let mut m = room(10, 10, 0.05);
    m.data[0] = OCCUPIED;
    let e = plan(&m, &cfg(0.125, 0.125, 0.05, 0.05)).unwrap_err();
    assert!(
        matches!(e, PlanError::StartBlocked { ix: 0, iy: 0, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("tile (0, 0)"), "{e}");
}

#[test]
fn bad_radius_and_empty_map_are_errors() {
    let m = room(10, 10, 0.05);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = plan(&m, &cfg(bad, 0.2, 0.1, 0.1)).unwrap_err();
        assert!(
            matches!(
                e,
                PlanError::Radius {
                    name: "tool_radius",
                    ..
                }
            ),
            "{e}"
        );
        let e = plan(&m, &cfg(0.2, bad, 0.1, 0.1)).unwrap_err();
        assert!(
            matches!(
                e,
                PlanError::Radius {
                    name: "robot_radius",
                    ..
                }
            ),
            "{e}"
        );
    }
    let e = plan(&room(0, 5, 0.05), &cfg(0.2, 0.2, 0.0, 0.0)).unwrap_err();
    assert!(matches!(e, PlanError::EmptyMap { .. }));
}

#[test]
fn lanes_cover_a_room_in_straight_lanes_one_tile_apart() {
    let c = PlannerConfig {
        algorithm: Algorithm::Lanes,
        ..cfg(0.25, 0.25, 0.0, 0.0)
    };
    let p = plan(&room(40, 20, 0.05), &c).expect("plan");
    // 4 x 2 tiles of 0.5 m: one lane out, one back.
    let ys: Vec<f64> = p.poses[3..].iter().map(|q| q.y).collect();
    assert!(ys.iter().all(|&y| y == 0.25 || y == 0.75), "{ys:?}");
    let last = p.poses.last().copied().expect("poses");
    assert_eq!((last.x, last.y), (0.25, 0.75));
    assert_eq!(p.stats.visited_tiles, 8);
}

/// A 30 m x 12 m hall at 0.05 m/px with a border wall and rows of pillars.
fn hall() -> OccupancyGrid {
    let (w, h) = (600, 240);
    let mut m = room(w, h, 0.05);
    for y in 0..h {
        for x in 0..w {
            let border = x < 2 || y < 2 || x >= w - 2 || y >= h - 2;
            let pillar = (x % 60) < 6 && (y % 40) < 6 && x > 20 && y > 20;
            if border || pillar {
                m.data[y * w + x] = OCCUPIED;
            }
        }
    }
    m
}

#[test]
fn large_hall_plans_fully_with_both_generators() {
    let m = hall();
    for algorithm in [Algorithm::Spiral, Algorithm::Lanes] {
        let c = PlannerConfig {
            algorithm,
            ..cfg(0.125, 0.125, 4.0, 4.0)
        };
        // Planning speed is measured by `covtune bench`, not asserted in tests.
        let p = plan(&m, &c).expect("plan");
        assert_eq!(p.stats.visited_tiles, p.stats.reachable_tiles);
        assert!(!p.stats.resigned);
    }
}

#[test]
fn cluttered_hall_plans_fully_with_both_generators() {
    // 30 m x 12 m at 0.05 m/px, 0.25 m tiles, ~20 % of the tiles hit by a random obstacle
    // pixel: many escapes, the spiral's worst case.
    let mut m = hall();
    let mut rng = super::spiral::tests::XorShift(42);
    for _ in 0..1150 {
        let (x, y) = (rng.below(600), rng.below(240));
        m.data[y * 600 + x] = OCCUPIED;
    }
    let x0 = 4.0;
    let mut y0 = 4.0;
    // Find a free start tile.
    while plan(&m, &cfg(0.125, 0.125, x0, y0)).is_err() {
        y0 += 0.25;
    }
    for algorithm in [Algorithm::Spiral, Algorithm::Lanes] {
        let c = PlannerConfig {
            algorithm,
            ..cfg(0.125, 0.125, x0, y0)
        };
        let p = plan(&m, &c).expect("plan");
        assert_eq!(p.stats.visited_tiles, p.stats.reachable_tiles);
        assert!(p.stats.escapes > 0);
    }
}

#[test]
fn escape_junction_emits_sections_with_no_length_and_no_rotation() {
    let g = TileGrid {
        cols: 4,
        rows: 4,
        tile_size: 1.0,
        origin_x: 0.0,
        origin_y: 0.0,
        blocked: vec![false; 16],
    };
    let blocked = vec![
        vec![false, false, true, false],
        vec![false, false, true, false],
        vec![false, false, true, false],
        vec![false; 4],
    ];
    let seq = spiral_stc(&blocked, (0, 0));
    let poses = emit_poses(&seq.cells, &g, Pose2::new(0.5, 0.5, 0.0));
    let idle = poses.windows(2).filter(|w| w[0] == w[1]).count();
    // One from the first corner pair, two from the triple junction tile (3, 0).
    assert_eq!(idle, 3, "{poses:?}");
    let three_half_pi = f64::from((std::f64::consts::PI * 1.5) as f32);
    let junction = Pose2::new(3.5, 0.5, three_half_pi);
    assert!(poses.windows(3).any(|w| w.iter().all(|p| *p == junction)));
    // Every pose after the start prefix sits on a tile centre.
    assert!(
        poses
            .iter()
            .all(|p| p.x.fract() == 0.5 && p.y.fract() == 0.5)
    );
}
