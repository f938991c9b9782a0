//! The maps shipped in `assets/maps/` load through the public map loader with the layout their
//! generator promises, and regenerating them reproduces the committed files byte for byte.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use covtune_core::map::{FREE, OCCUPIED, OccupancyGrid};

#[path = "../../examples/make_maps.rs"]
#[allow(dead_code)] // the example's `main` is not called from here
mod make_maps;

fn maps_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/maps")
}

fn load(name: &str) -> OccupancyGrid {
    let path = maps_dir().join(format!("{name}.yaml"));
    OccupancyGrid::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The value of the cell containing world point (x, y) [m].
fn at(g: &OccupancyGrid, x: f64, y: f64) -> i8 {
    let (ix, iy) = g
        .cell_at(x, y)
        .unwrap_or_else(|| panic!("({x}, {y}) is off the map"));
    g.get(ix, iy)
}

#[test]
fn regenerating_reproduces_the_committed_files() {
    let dir = tempfile::tempdir().unwrap();
    for m in make_maps::all_maps() {
        m.write(dir.path()).unwrap();
        for ext in ["pgm", "yaml"] {
            let file = format!("{}.{ext}", m.name);
            let fresh = std::fs::read(dir.path().join(&file)).unwrap();
            let committed = std::fs::read(maps_dir().join(&file)).unwrap();
            assert!(
                fresh == committed,
                "assets/maps/{file} is stale: run `cargo run --example make_maps`"
            );
        }
    }
}

#[test]
fn every_shipped_map_is_listed_by_the_generator() {
    let mut shipped: Vec<String> = std::fs::read_dir(maps_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    shipped.sort();
    let mut generated: Vec<String> = make_maps::all_maps()
        .iter()
        .flat_map(|m| [format!("{}.pgm", m.name), format!("{}.yaml", m.name)])
        .collect();
    generated.sort();
    assert_eq!(shipped, generated);
}

#[test]
fn room_is_a_walled_six_by_four_metre_box() {
    let g = load("room");
    assert_eq!((g.width, g.height, g.resolution), (120, 80, 0.05));
    assert_eq!((g.origin_x, g.origin_y), (0.0, 0.0));
    assert_eq!(at(&g, 0.1, 2.0), OCCUPIED);
    assert_eq!(at(&g, 5.9, 2.0), OCCUPIED);
    assert_eq!(at(&g, 3.0, 0.1), OCCUPIED);
    assert_eq!(at(&g, 3.0, 3.9), OCCUPIED);
    assert_eq!(at(&g, 0.26, 0.26), FREE);
    assert_eq!(at(&g, 5.74, 3.74), FREE);
    let free = g.data.iter().filter(|&&v| v == FREE).count();
    assert_eq!(free, 110 * 70);
}

#[test]
fn hall_matches_the_logged_layout() {
    let g = load("hall");
    assert_eq!((g.width, g.height, g.resolution), (600, 240, 0.05));
    assert_eq!((g.origin_x, g.origin_y), (-25.0, 3.75));
    // Walls: left [-25, -24.75), right [4.25, 5.0), bottom [3.75, 4.0), top [15.5, 15.75).
    assert_eq!(at(&g, -24.76, 10.0), OCCUPIED);
    assert_eq!(at(&g, 4.26, 10.0), OCCUPIED);
    assert_eq!(at(&g, 4.99, 10.0), OCCUPIED);
    assert_eq!(at(&g, 0.0, 3.99), OCCUPIED);
    assert_eq!(at(&g, 0.0, 15.51), OCCUPIED);
    assert_eq!(at(&g, 0.0, 15.49), FREE);
    // The first eight 0.25 m lanes (y in [4, 6)) are free wall to wall, x in [-24.75, 4.25).
    let (c0, r0) = g.cell_at(-24.75 + 0.01, 4.0 + 0.01).unwrap();
    let (c1, r1) = g.cell_at(4.25 - 0.01, 6.0 - 0.01).unwrap();
    assert_eq!((c0, c1 + 1), (5, 585));
    for iy in r0..=r1 {
        for ix in c0..=c1 {
            assert_eq!(g.get(ix, iy), FREE, "cell {ix}, {iy}");
        }
    }
    // First lane's 0.25 m tile centres run from x = -24.625 to 4.125 at y = 4.125.
    assert_eq!(at(&g, -24.625, 4.125), FREE);
    assert_eq!(at(&g, 4.125, 4.125), FREE);
    // Pillars: 0.5 m squares, all above y = 6.
    for (x, y) in [(-18.0, 8.0), (-14.0, 13.0), (-10.0, 11.0), (-2.5, 8.0)] {
        assert_eq!(at(&g, x + 0.25, y + 0.25), OCCUPIED, "pillar at ({x}, {y})");
        assert_eq!(
            at(&g, x - 0.01, y + 0.25),
            FREE,
            "left of pillar at ({x}, {y})"
        );
        assert_eq!(
            at(&g, x + 0.51, y + 0.25),
            FREE,
            "right of pillar at ({x}, {y})"
        );
    }
    let occupied = g.data.iter().filter(|&&v| v == OCCUPIED).count();
    assert_eq!(occupied, 600 * 240 - 580 * 230 + 4 * 100);
}

#[test]
fn office_has_rooms_doors_corridor_and_clutter() {
    let g = load("office");
    assert_eq!((g.width, g.height, g.resolution), (400, 280, 0.05));
    assert_eq!((g.origin_x, g.origin_y), (0.0, 0.0));
    assert_eq!(at(&g, 0.1, 7.0), OCCUPIED, "west outer wall");
    assert_eq!(at(&g, 10.0, 7.0), FREE, "corridor");
    assert_eq!(at(&g, 2.0, 5.9), OCCUPIED, "corridor south wall");
    assert_eq!(at(&g, 2.0, 8.1), OCCUPIED, "corridor north wall");
    assert_eq!(at(&g, 7.1, 3.0), OCCUPIED, "south room divider");
    assert_eq!(at(&g, 10.1, 10.0), OCCUPIED, "north room divider");
    assert_eq!(at(&g, 1.5, 1.4), OCCUPIED, "desk");
    assert_eq!(at(&g, 11.75, 6.75), OCCUPIED, "box in the corridor");
    // Door openings are at least 1 m wide: free across their full width.
    let doors = [
        (3.0, 4.25, 5.9),
        (9.5, 10.75, 5.9),
        (16.0, 17.25, 5.9),
        (4.0, 5.25, 8.1),
        (14.5, 15.75, 8.1),
    ];
    for (x0, x1, y) in doors {
        assert!(x1 - x0 >= 1.0);
        let mut x = x0 + 0.025;
        while x < x1 {
            assert_eq!(at(&g, x, y), FREE, "door ({x0}..{x1}, {y}) at x = {x}");
            x += 0.05;
        }
    }
    for y in [12.025, 12.6, 13.225] {
        assert_eq!(
            at(&g, 10.1, y),
            FREE,
            "door between the north rooms at y = {y}"
        );
    }
}
