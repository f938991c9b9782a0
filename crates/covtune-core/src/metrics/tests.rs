//! Every metric on a synthetic run whose answer is derived by hand in the test.

use std::f64::consts::{FRAC_PI_2, PI};

use super::*;
use crate::map::{FREE, OCCUPIED};
use crate::trace::{CarrotSample, Divergence, PlantSample, SectionRecord, TickRecord};

/// Plant sample `i` of a 100 Hz trace.
fn t(i: usize) -> f64 {
    i as f64 / 100.0
}

fn sample(i: usize, x: f64, y: f64, yaw: f64, v: f64) -> PlantSample {
    PlantSample {
        t_s: t(i),
        world_from_robot: Pose2::new(x, y, yaw),
        v,
        ..PlantSample::default()
    }
}

fn section(index: usize, start_s: f64, from: Pose2, to: Pose2, duration_s: f64) -> SectionRecord {
    SectionRecord {
        index,
        start_s,
        world_from_start: from,
        world_from_end: to,
        length_m: (to.x - from.x).hypot(to.y - from.y),
        yaw_change_rad: to.yaw - from.yaw,
        duration_s,
    }
}

fn carrot(i: usize, v: f64, set_speed: f64) -> CarrotSample {
    CarrotSample {
        t_s: t(i),
        v,
        set_speed,
        ..CarrotSample::default()
    }
}

/// Metrics of `trace` on `path` without a map, tool radius 0.1 m (lanes from 0.4 m).
fn metrics(trace: &Trace, path: &[Pose2]) -> Metrics {
    compute(&input_without_map(trace, path))
}

/// What the metrics of `trace` on `path` are computed from: no map, no tiles, tool radius 0.1 m
/// (lanes from 0.4 m), carrot mode with l = 0.
pub(crate) fn input_without_map<'a>(trace: &'a Trace, path: &'a [Pose2]) -> MetricsInput<'a> {
    MetricsInput {
        trace,
        path,
        map: None,
        grid: None,
        robot_radius: 0.0,
        tool_radius: 0.1,
        unknown_is_free: true,
        l: 0.0,
        track_base_link: false,
        preset: "test".to_owned(),
    }
}

/// A 10 m path along +x and one translating section over it, lasting 100 s.
fn straight() -> (Vec<Pose2>, SectionRecord) {
    let (a, b) = (Pose2::new(0.0, 0.0, 0.0), Pose2::new(10.0, 0.0, 0.0));
    (vec![a, b], section(0, 0.0, a, b, 100.0))
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn a_drive_beside_a_straight_path_deviates_by_exactly_its_offset_on_either_side() {
    let (path, sec) = straight();
    for offset in [0.01, -0.01, 0.003, 0.25, -0.4] {
        let plant = (0..1000)
            .map(|i| sample(i, i as f64 * 0.01, offset, 0.0, 1.0))
            .collect();
        let trace = Trace {
            plant,
            sections: vec![sec],
            ..Trace::default()
        };
        let line = path::PathLine::new(&path, 0.4);
        let along = path::follow(&line, &trace.plant, 1.0);
        assert!(along.iter().all(|p| p.deviation == offset), "{offset}");
        let m = metrics(&trace, &path);
        for v in [m.path_deviation_p95_m, m.path_deviation_max_m] {
            assert_eq!(v, offset.abs());
        }
        assert!(close(
            m.path_deviation_rms_m,
            offset.abs(),
            1e-12 * offset.abs()
        ));
        // The one 10 m segment is a lane: lanes hold every sample, transits none.
        assert!(close(
            m.lane_deviation_rms_m,
            offset.abs(),
            1e-12 * offset.abs()
        ));
        assert_eq!(m.transit_deviation_max_m, 0.0);
        assert_eq!(m.path_heading_max_rad, 0.0);
        // The last sample is at x = 9.99 of 10 m.
        assert!(
            close(m.path_progress_pct, 99.9, 1e-9),
            "{}",
            m.path_progress_pct
        );
    }
}

#[test]
fn deviation_counts_only_while_the_target_translates_and_splits_lanes_from_transits() {
    // A 1 m lane along +x, then a 0.3 m transit along +y (shorter than 0.4 m: a transit). The
    // robot runs 0.02 m right of the lane, then 0.05 m right of the transit (x = 1.05): outside
    // the corner, so each sample is nearest its own segment.
    let path = [
        Pose2::new(0.0, 0.0, 0.0),
        Pose2::new(1.0, 0.0, 0.0),
        Pose2::new(1.0, 0.3, FRAC_PI_2),
    ];
    let mut plant: Vec<_> = (0..100)
        .map(|i| sample(i, i as f64 * 0.01, -0.02, 0.0, 1.0))
        .collect();
    plant.extend((1..=30).map(|k| sample(100 + k, 1.05, 0.01 * k as f64, FRAC_PI_2, 1.0)));
    // Samples 0..=4 are before the first section and do not count.
    plant.insert(0, sample(0, 0.0, 0.7, 0.0, 0.0));
    for (i, s) in plant.iter_mut().enumerate() {
        s.t_s = t(i);
    }
    let trace = Trace {
        sections: vec![
            section(0, t(1), path[0], path[1], 1.0),
            section(1, t(101), path[1], path[2], 0.3),
        ],
        plant,
        ..Trace::default()
    };
    let m = metrics(&trace, &path);
    assert!(close(m.lane_deviation_rms_m, 0.02, 1e-15), "{m:?}");
    assert!(close(m.transit_deviation_rms_m, 0.05, 1e-12), "{m:?}");
    assert!(close(m.transit_deviation_max_m, 0.05, 1e-12));
    // 100 lane samples at 0.02 and 30 transit samples at 0.05.
    let rms = ((100.0 * 0.02f64.powi(2) + 30.0 * 0.05f64.powi(2)) / 130.0).sqrt();
    assert!(close(m.path_deviation_rms_m, rms, 1e-12));
    assert!(close(m.path_deviation_max_m, 0.05, 1e-12));
}

#[test]
fn progress_stays_on_its_lane_when_the_robot_is_nearer_the_next_lane() {
    // Two 20 m lanes 0.3 m apart joined by a transit; the robot drives the first half of the
    // first lane 0.2 m to its left, 0.1 m from the second lane, so a nearest-point projection
    // onto the whole path would put it on the second lane. Progress stays on the first lane.
    let path = [
        Pose2::new(0.0, 0.0, 0.0),
        Pose2::new(20.0, 0.0, 0.0),
        Pose2::new(20.0, 0.3, FRAC_PI_2),
        Pose2::new(0.0, 0.3, PI),
    ];
    let line = path::PathLine::new(&path, 0.4);
    let plant: Vec<_> = (0..1000)
        .map(|i| sample(i, i as f64 * 0.01, 0.2, 0.0, 1.0))
        .collect();
    for look_ahead in [0.1, 1.0, 2.0] {
        let along = path::follow(&line, &plant, look_ahead);
        for (p, s) in along.iter().zip(&plant) {
            assert_eq!(p.segment, 0, "look-ahead {look_ahead} at {s:?}");
            assert_eq!(p.s, s.world_from_robot.x);
            assert_eq!(p.deviation, 0.2);
        }
    }
}

#[test]
fn progress_moves_on_past_a_spike_the_robot_stops_short_of() {
    // Down a lane to (0, 0), back up the same line: the robot stops 0.5 m short of the tip (a
    // control point 0.5 m ahead reached it) and drives back up. With the look-ahead of l = 0.5
    // the progress passes the tip: it is on the return segment once the robot moves back up.
    let path = [
        Pose2::new(0.0, 3.0, -FRAC_PI_2),
        Pose2::new(0.0, 0.0, -FRAC_PI_2),
        Pose2::new(0.0, 3.0, FRAC_PI_2),
    ];
    let line = path::PathLine::new(&path, 0.4);
    let mut plant: Vec<_> = (0..=250)
        .map(|i| sample(i, 0.0, 3.0 - i as f64 * 0.01, -FRAC_PI_2, 1.0))
        .collect();
    plant.extend((1..=100).map(|k| sample(250 + k, 0.0, 0.5 + k as f64 * 0.01, -FRAC_PI_2, -1.0)));
    let along = path::follow(&line, &plant, path::look_ahead(0.5));
    let last = along.last().unwrap();
    assert_eq!(last.segment, 1);
    // 3 m down, 0.5 + 1.0 m back up from the tip.
    assert!(close(last.s, 4.5, 1e-9), "{last:?}");
    assert!(last.deviation.abs() < 1e-12);
    // The same run matched within a 0.4 m look-ahead (less than the 1 m of path it cut off)
    // stays at the lowest point reached.
    let stuck = path::follow(&line, &plant, 0.4);
    assert!(close(stuck.last().unwrap().s, 2.5, 1e-9));
    assert!(close(stuck.last().unwrap().deviation.abs(), 1.0, 1e-9));
}

#[test]
fn heading_is_measured_against_the_tangent_turned_by_pi_when_tracking_backwards() {
    let (path, sec) = straight();
    for (l, yaw, error) in [(0.5, 0.1, 0.1), (0.5, -0.2, 0.2), (-0.5, PI + 0.1, 0.1)] {
        let trace = Trace {
            plant: (0..100)
                .map(|i| sample(i, 0.01 * i as f64, 0.0, yaw, 1.0))
                .collect(),
            sections: vec![sec],
            ..Trace::default()
        };
        let m = compute(&MetricsInput {
            l,
            ..input_without_map(&trace, &path)
        });
        assert!(
            close(m.path_heading_rms_rad, error, 1e-12),
            "{l} {yaw}: {m:?}"
        );
        assert!(close(m.path_heading_max_rad, error, 1e-12));
    }
}

#[test]
fn tracking_error_splits_the_steered_point_against_the_goal_along_and_across() {
    // Goal at (1, 0) heading +x; robot at (0, 0.2) heading +x; control point 0.5 m ahead.
    let tick = |robot: Pose2, goal: Pose2, saturated: bool| TickRecord {
        world_from_robot_true: robot,
        world_from_goal: goal,
        saturated,
        ..TickRecord::default()
    };
    let goal = Pose2::new(1.0, 0.0, 0.0);
    let ticks = [
        tick(Pose2::new(0.0, 0.2, 0.0), goal, false),
        // Ahead of the goal by 0.5 m (control point at 2.0), 0.1 m to its right.
        tick(Pose2::new(1.5, -0.1, 0.0), goal, true),
    ];
    let carrot = motion::tracking(&ticks, 0.5, false);
    assert!(
        close(carrot.lag_mean, (0.5 - 1.0) / 2.0, 1e-15),
        "{carrot:?}"
    );
    assert!(close(carrot.lag_max, 1.0, 1e-15));
    assert!(close(carrot.cross_mean, 0.15, 1e-15));
    assert!(close(carrot.cross_max, 0.2, 1e-15));
    assert_eq!(carrot.saturation_pct, 50.0);
    // With track_base_link base_link itself is steered: lags 1.0 and -0.5.
    let base = motion::tracking(&ticks, 0.5, true);
    assert!(close(base.lag_mean, 0.25, 1e-15));
    assert!(close(base.lag_max, 1.0, 1e-15));
    // Tracking backwards (l < 0): travel is against the goal's heading, so a robot behind the
    // goal in travel terms is at larger x. base_link at (1.5, 0) with l = -0.5 steers the point
    // (1.0, 0): no lag; at (2.0, 0) it lags 0.5 m.
    let backwards = [
        tick(Pose2::new(1.5, 0.0, 0.0), goal, false),
        tick(Pose2::new(2.0, 0.0, 0.0), goal, false),
    ];
    let b = motion::tracking(&backwards, -0.5, false);
    assert!(close(b.lag_mean, 0.25, 1e-15), "{b:?}");
    // A goal heading +y: along and across turn with it.
    let up = [tick(
        Pose2::new(0.3, -1.0, FRAC_PI_2),
        Pose2::new(0.0, 0.0, FRAC_PI_2),
        false,
    )];
    let u = motion::tracking(&up, 0.0, false);
    assert!(
        close(u.lag_mean, 1.0, 1e-15) && close(u.cross_max, 0.3, 1e-15),
        "{u:?}"
    );
}

#[test]
fn a_scripted_turn_gives_its_overshoot_settle_time_rate_reversals_and_drift() {
    // A quarter turn left from yaw 0, planned 2 s. The robot reaches pi/2 + 0.1 at 2 s, holds
    // pi/2 + 0.03 from 2.3 s and pi/2 from 2.6 s; its yaw rate changes sign at 2.0 s and 2.1 s;
    // it is 0.05 m from the corner at 1 s.
    let corner = Pose2::new(2.0, 1.0, 0.0);
    let end = Pose2::new(2.0, 1.0, FRAC_PI_2);
    let plant: Vec<PlantSample> = (0..500)
        .map(|i| {
            let ts = t(i);
            let yaw = if i < 200 {
                (FRAC_PI_2 + 0.1) * ts / 2.0
            } else if i < 230 {
                FRAC_PI_2 + 0.1
            } else if i < 260 {
                FRAC_PI_2 + 0.03
            } else {
                FRAC_PI_2
            };
            let w = match i {
                0..200 => 0.8,
                200..210 => -0.5,
                210..220 => 0.5,
                _ => 0.0,
            };
            let x = if i == 100 { 2.05 } else { 2.0 };
            PlantSample {
                w,
                ..sample(i, x, 1.0, yaw, 0.0)
            }
        })
        .collect();
    let trace = Trace {
        plant,
        sections: vec![section(3, 0.0, corner, end, 2.0)],
        ..Trace::default()
    };
    let list = turns::turns(&trace);
    assert_eq!(list.len(), 1);
    let turn = &list[0];
    assert_eq!(turn.section, 3);
    assert!(close(turn.overshoot_rad, 0.1, 1e-12), "{turn:?}");
    // The last sample outside 0.05 rad is at 2.29 s: settled at 2.3 s, 0.3 s past the plan.
    assert!(close(turn.settle_s.unwrap(), 2.3, 1e-12), "{turn:?}");
    assert_eq!(turn.rate_reversals, 2);
    assert!(close(turn.drift_m, 0.05, 1e-12));
    let m = metrics(&trace, &[corner, end]);
    assert_eq!(m.turns, 1);
    assert!(close(m.turn_settle_excess_max_s, 0.3, 1e-12));
    assert_eq!(m.turns_unsettled, 0);
    assert_eq!(m.turn_rate_reversals_max, 2);
    assert!(close(m.turn_overshoot_mean_rad, 0.1, 1e-12));
    assert_eq!(m.turn_list, list);
}

#[test]
fn a_half_turn_is_measured_without_wrapping_and_an_unsettled_turn_is_counted() {
    // A half turn right (yaw 0 to -pi) overshooting to -pi - 0.2 and staying there: the error
    // is followed continuously, so the overshoot is 0.2 (a wrapped error would read 2pi - 0.2).
    let corner = Pose2::new(0.0, 0.0, 0.0);
    let end = Pose2::new(0.0, 0.0, -PI);
    let plant: Vec<PlantSample> = (0..400)
        .map(|i| {
            let yaw = -(PI + 0.2) * (t(i) / 3.0).min(1.0);
            sample(i, 0.0, 0.0, yaw, 0.0)
        })
        .collect();
    let trace = Trace {
        plant,
        sections: vec![section(0, 0.0, corner, end, 3.0)],
        ..Trace::default()
    };
    let turn = &turns::turns(&trace)[0];
    assert!(close(turn.overshoot_rad, 0.2, 1e-12), "{turn:?}");
    assert_eq!(turn.settle_s, None);
    let s = turns::summary(std::slice::from_ref(turn));
    assert_eq!(s.unsettled, 1);
    assert_eq!(s.settle_excess_max, 0.0);
}

#[test]
fn speed_is_compared_with_the_targets_speed_at_the_same_instant() {
    // The target runs at 0.5 m/s (set speed 0.5); the plant too, but at 0.6 m/s for 0.5 s
    // (samples 100..150) and at 0.505 m/s (within 2 %) for 1 s.
    let (path, sec) = straight();
    let plant: Vec<_> = (0..600)
        .map(|i| {
            let v = match i {
                100..150 => 0.6,
                300..400 => 0.505,
                _ => 0.5,
            };
            sample(i, 0.005 * i as f64, 0.0, 0.0, v)
        })
        .collect();
    let trace = Trace {
        plant,
        carrot: (0..600).step_by(2).map(|i| carrot(i, 0.5, 0.5)).collect(),
        sections: vec![sec],
        ..Trace::default()
    };
    let m = metrics(&trace, &path);
    assert!(close(m.speed_over_target_max_mps, 0.1, 1e-12), "{m:?}");
    // The top 50 of 600 samples are 0.1 over, so the 99th percentile (rank 594) is among them.
    assert!(close(m.speed_over_target_p99_mps, 0.1, 1e-12));
    assert!(
        close(m.speed_above_target_s, 0.5, 1e-9),
        "{}",
        m.speed_above_target_s
    );
    assert!(close(m.speed_over_set_max_mps, 0.1, 1e-12));
    assert!(close(m.speed_over_set_pct, 20.0, 1e-9));
    assert!(close(m.lane_speed_over_set_pct, 20.0, 1e-9));
    assert!(close(m.lane_speed_over_target_max_mps, 0.1, 1e-12));
}

#[test]
fn a_live_lower_set_speed_is_the_reference_from_its_change_on() {
    // Set speed 0.85 m/s for 1 s, then 0.25 m/s; the plant follows the target exactly. Against
    // the preset's first set speed nothing overshoots; against the later one neither: 0 %.
    // A plant 0.05 m/s over the new set speed gives 20 %, not (0.3 - 0.85) < 0.
    let (path, sec) = straight();
    for (extra, pct) in [(0.0, 0.0), (0.05, 20.0)] {
        let v_of = |i: usize| if i < 100 { 0.85 } else { 0.25 };
        let plant = (0..300)
            .map(|i| {
                sample(
                    i,
                    0.0,
                    0.0,
                    0.0,
                    v_of(i) + if i >= 150 { extra } else { 0.0 },
                )
            })
            .collect();
        let trace = Trace {
            plant,
            carrot: (0..300).map(|i| carrot(i, v_of(i), v_of(i))).collect(),
            sections: vec![sec],
            ..Trace::default()
        };
        let m = metrics(&trace, &path);
        assert!(close(m.speed_over_set_pct, pct, 1e-9), "{extra}: {m:?}");
    }
}

#[test]
fn once_the_path_has_ended_the_target_speed_is_zero() {
    let (path, _) = straight();
    // One 0.5 s section; the plant still moves at 0.1 m/s after it.
    let sec = section(0, 0.0, path[0], path[1], 0.5);
    let trace = Trace {
        plant: (0..100).map(|i| sample(i, 0.0, 0.0, 0.0, 0.1)).collect(),
        carrot: (0..50).map(|i| carrot(i, 0.1, 0.1)).collect(),
        sections: vec![sec],
        completed: true,
        end_s: 1.0,
        ..Trace::default()
    };
    let m = metrics(&trace, &path);
    assert!(close(m.speed_over_target_max_mps, 0.1, 1e-12), "{m:?}");
}

#[test]
fn reversing_events_spend_a_tenth_of_a_second_below_minus_a_centimetre_per_second() {
    // Samples every 10 ms. Samples 10..30 at -0.05 m/s: one event of 0.2 s. Samples 50..55:
    // only 0.05 s: none. Dithering at -0.005 m/s (70..200): backwards, never below -0.01:
    // none. Samples 220..230 and 235..245 at -0.05 with -0.005 between: one manoeuvre
    // whose speed wobbles, 0.2 s below -0.01 in all: one event of 0.25 s.
    let plant: Vec<_> = (0..300)
        .map(|i| {
            let v = match i {
                10..30 | 50..55 | 220..230 | 235..245 => -0.05,
                70..200 | 230..235 => -0.005,
                _ => 0.2,
            };
            sample(i, 0.0, 0.0, 0.0, v)
        })
        .collect();
    let trace = Trace {
        plant,
        ..Trace::default()
    };
    let m = metrics(&trace, &[]);
    assert_eq!(m.reversing_events, 2);
    assert!(
        close(m.reversing_time_s, 0.2 + 0.25, 1e-9),
        "{}",
        m.reversing_time_s
    );
    let distance = 0.05 * 0.2 + (0.05 * 0.2 + 0.005 * 0.05);
    assert!(
        close(m.reversing_distance_m, distance, 1e-12),
        "{}",
        m.reversing_distance_m
    );
    // No path, no turn: the events count as transits'.
    assert_eq!(
        (
            m.reversing_in_turns,
            m.reversing_on_lanes,
            m.reversing_in_transits
        ),
        (0, 0, 2)
    );
}

#[test]
fn reversing_events_are_placed_in_turns_on_lanes_or_in_transits() {
    // Lane (0,0)-(5,0), a quarter turn at (5,0) from 1 s to 2 s, then a 0.3 m transit. Events
    // start at 0.5 s (lane), 2.5 s (within 1 s after the turn) and 4 s (on the transit).
    let a = Pose2::new(0.0, 0.0, 0.0);
    let b = Pose2::new(5.0, 0.0, 0.0);
    let c = Pose2::new(5.0, 0.0, FRAC_PI_2);
    let d = Pose2::new(5.0, 0.3, FRAC_PI_2);
    let path = [a, b, c, d];
    let plant: Vec<_> = (0..500)
        .map(|i| {
            let x = (i as f64 * 0.05).min(5.0);
            let y = if i >= 390 {
                0.01 * (i - 390) as f64
            } else {
                0.0
            };
            let v = if matches!(i, 50..70 | 250..270 | 400..420) {
                -0.1
            } else {
                0.1
            };
            sample(i, x, y.min(0.3), 0.0, v)
        })
        .collect();
    let trace = Trace {
        plant,
        sections: vec![
            section(0, 0.0, a, b, 1.0),
            section(1, 1.0, b, c, 1.0),
            section(2, 2.0, c, d, 3.0),
        ],
        ..Trace::default()
    };
    let m = metrics(&trace, &path);
    assert_eq!(m.reversing_events, 3);
    assert_eq!(
        (
            m.reversing_in_turns,
            m.reversing_on_lanes,
            m.reversing_in_transits
        ),
        (1, 1, 1)
    );
}

#[test]
fn a_constant_jerk_profile_gives_that_jerk() {
    // v = j t^2 / 2 over 3 s: the second difference of the moving average is j exactly (up to
    // rounding); the yaw rate likewise with its own jerk.
    for (j, k) in [(2.0, -0.5), (0.3, 4.0)] {
        let plant: Vec<_> = (0..300)
            .map(|i| PlantSample {
                w: k * t(i).powi(2) / 2.0,
                ..sample(i, 0.0, 0.0, 0.0, j * t(i).powi(2) / 2.0)
            })
            .collect();
        let jerk = motion::jerk(&plant);
        assert!(close(jerk.linear_rms, j, 1e-6 * j.abs()), "{jerk:?}");
        assert!(close(jerk.linear_max, j, 1e-6 * j.abs()));
        assert!(close(jerk.angular_rms, k.abs(), 1e-6 * k.abs()));
        assert!(close(jerk.angular_max, k.abs(), 1e-6 * k.abs()));
    }
    // Constant acceleration: no jerk.
    let ramp: Vec<_> = (0..300)
        .map(|i| sample(i, 0.0, 0.0, 0.0, 0.2 * t(i)))
        .collect();
    assert!(motion::jerk(&ramp).linear_max < 1e-9);
}

#[test]
fn jerk_does_not_depend_on_the_controller_rate_only_on_the_plants_motion() {
    // The jerk reads only the plant's 100 Hz samples: ticks at any rate do not enter.
    let plant: Vec<_> = (0..300)
        .map(|i| sample(i, 0.0, 0.0, 0.0, t(i).powi(3)))
        .collect();
    let ticks_20 = (0..60)
        .map(|i| TickRecord {
            t_s: i as f64 * 0.05,
            v: 99.0,
            ..TickRecord::default()
        })
        .collect::<Vec<_>>();
    let a = metrics(
        &Trace {
            plant: plant.clone(),
            ..Trace::default()
        },
        &[],
    );
    let b = metrics(
        &Trace {
            plant,
            ticks: ticks_20,
            ..Trace::default()
        },
        &[],
    );
    assert_eq!(a.jerk_rms_mps3, b.jerk_rms_mps3);
}

/// A `cols` x `rows` map of 1 m cells at the origin, free but for `occupied` cells.
fn toy_map(cols: usize, rows: usize, occupied: &[(usize, usize)]) -> OccupancyGrid {
    let mut data = vec![FREE; cols * rows];
    for &(x, y) in occupied {
        data[y * cols + x] = OCCUPIED;
    }
    OccupancyGrid {
        width: cols,
        height: rows,
        resolution: 1.0,
        origin_x: 0.0,
        origin_y: 0.0,
        data,
    }
}

fn cover(map: &OccupancyGrid, plant: &[PlantSample], robot: f64, tool: f64) -> coverage::Coverage {
    coverage::coverage(&coverage::CoverageInput {
        map,
        grid: None,
        plant,
        robot_radius: robot,
        tool_radius: tool,
        unknown_is_free: false,
    })
}

#[test]
fn floor_coverage_counts_the_floor_the_tool_can_reach_from_the_start() {
    // 6 x 5 cells of 1 m, all free. Robot radius 1 m: base_link can stand only farther than 1 m
    // from the border, on the 4 x 3 inner cells; tool radius 1 m grows that by the four
    // neighbours, so every cell but the 4 corners (sqrt 2 from the nearest inner cell) is
    // reachable floor: 26 cells. One footprint at the centre of cell (2, 2) covers it and its
    // 4 neighbours: 5 / 26.
    let map = toy_map(6, 5, &[]);
    let once = [sample(0, 2.5, 2.5, 0.0, 0.0)];
    let c = cover(&map, &once, 1.0, 1.0);
    assert!(close(c.floor_pct, 100.0 * 5.0 / 26.0, 1e-12), "{c:?}");
    assert_eq!(c.floor_overlap_pct, 0.0);
    // A wall (column 4) cuts the map: with robot radius 0 and tool radius 0.5 the floor is the
    // 4 x 5 cells left of it. A drive along row 2 from x = 0.5 to 3.5 (footprints every 5 cm)
    // covers its 4 cells: 4 / 20; coming back after more than 1 s covers them twice.
    let walled = toy_map(6, 5, &[(4, 0), (4, 1), (4, 2), (4, 3), (4, 4)]);
    let mut drive: Vec<_> = (0..=300)
        .map(|i| sample(i, 0.5 + 0.01 * i as f64, 2.5, 0.0, 1.0))
        .collect();
    let c = cover(&walled, &drive, 0.0, 0.5);
    assert!(close(c.floor_pct, 20.0, 1e-12), "{c:?}");
    assert_eq!(c.floor_overlap_pct, 0.0);
    drive.extend((0..=300).map(|k| sample(301 + 200 + k, 3.5 - 0.01 * k as f64, 2.5, PI, 1.0)));
    let c = cover(&walled, &drive, 0.0, 0.5);
    assert!(close(c.floor_overlap_pct, 20.0, 1e-12), "{c:?}");
}

#[test]
fn a_cell_within_the_tool_radius_of_the_track_is_covered_wherever_the_track_points_fall() {
    // The wall of column 4 leaves 20 cells of floor. base_link drives along y = 2.9999 from
    // x = 0.3 + phase to 3.7, samples 1 cm apart: the centres of row 2 (y = 2.5) lie 0.4999 m
    // from the track, inside the 0.5 m tool, those of row 3 0.5001 m, outside. Footprints only
    // at the track points (every 5 cm) would reach a centre of row 2 only within 1 cm of one
    // of them in x (sqrt(0.5^2 - 0.4999^2)), so most phases would miss cells; the swept tool
    // covers the 4 cells of row 2 at every phase: 4 / 20.
    let walled = toy_map(6, 5, &[(4, 0), (4, 1), (4, 2), (4, 3), (4, 4)]);
    for k in 0..10 {
        let phase = 0.005 * k as f64;
        let n = ((3.4 - phase) / 0.01) as usize;
        let drive: Vec<_> = (0..=n)
            .map(|i| sample(i, 0.3 + phase + 0.01 * i as f64, 2.9999, 0.0, 1.0))
            .collect();
        let c = cover(&walled, &drive, 0.0, 0.5);
        assert!(close(c.floor_pct, 20.0, 1e-12), "phase {phase}: {c:?}");
    }
}

#[test]
fn floor_coverage_does_not_depend_on_the_planners_tiles() {
    // The same floor, run and tool: plan coverage changes with the tile grid, floor coverage
    // does not. Tiles of 3 m: the left tile column (cells x 0..3) is free, the right blocked.
    let map = toy_map(6, 3, &[]);
    let drive: Vec<_> = (0..=200)
        .map(|i| sample(i, 0.5 + 0.01 * i as f64, 1.5, 0.0, 1.0))
        .collect();
    let grid = |blocked: Vec<bool>| TileGrid {
        cols: 2,
        rows: 1,
        tile_size: 3.0,
        origin_x: 0.0,
        origin_y: 0.0,
        blocked,
    };
    let run = |g: &TileGrid| {
        coverage::coverage(&coverage::CoverageInput {
            map: &map,
            grid: Some(g),
            plant: &drive,
            robot_radius: 0.0,
            tool_radius: 0.5,
            unknown_is_free: false,
        })
    };
    let open = run(&grid(vec![false, false]));
    let half = run(&grid(vec![false, true]));
    // Cells 0..3 of row 1 covered, of 18.
    assert!(close(open.floor_pct, 100.0 / 6.0, 1e-12), "{open:?}");
    assert_eq!(open.floor_pct, half.floor_pct);
    assert!(close(open.plan_pct.unwrap(), 100.0 / 6.0, 1e-12));
    // The plan's area is the left 9 cells, 3 of them covered.
    assert!(close(half.plan_pct.unwrap(), 100.0 / 3.0, 1e-12));
    let right_only = run(&grid(vec![true, false]));
    // The start's tile is blocked: no plan area.
    assert_eq!(right_only.plan_pct, Some(0.0));
}

#[test]
fn the_plant_limit_share_counts_samples_at_a_limit() {
    let plant: Vec<_> = (0..8)
        .map(|i| PlantSample {
            at_limit: i % 4 == 0,
            ..sample(i, 0.0, 0.0, 0.0, 0.0)
        })
        .collect();
    let m = metrics(
        &Trace {
            plant,
            ..Trace::default()
        },
        &[],
    );
    assert_eq!(m.plant_limit_pct, 25.0);
}

#[test]
fn a_diverged_run_reports_when_and_why() {
    let trace = Trace {
        diverged: Some(Divergence {
            t_s: 12.5,
            reason: "left the map".to_owned(),
        }),
        ..Trace::default()
    };
    let m = metrics(&trace, &[]);
    assert!(m.diverged);
    assert_eq!(m.diverged_at_s, 12.5);
    assert_eq!(m.diverged_reason, "left the map");
    let json = serde_json::to_string(&m).unwrap();
    assert!(json.contains("\"diverged\":true") && json.contains("\"diverged_at_s\":12.5"));
}

#[test]
fn maxima_propagate_nan_instead_of_dropping_it() {
    assert!(max_of([1.0, f64::NAN, 2.0]).is_nan());
    assert!(signed_max([-1.0, f64::NAN]).is_nan());
    assert_eq!(max_of([1.0, 3.0, 2.0]), 3.0);
    assert_eq!(max_of(std::iter::empty()), 0.0);
    assert_eq!(signed_max([-3.0, -1.0]), -1.0);
}

#[test]
fn json_holds_every_metric_in_table_order_then_the_extras() {
    let json = serde_json::to_string(&Metrics {
        sections: 3,
        completed: true,
        floor_coverage_pct: 97.5,
        ..Metrics::default()
    })
    .unwrap();
    let keys: Vec<&str> = METRICS
        .iter()
        .map(|m| m.key)
        .chain(["diverged_reason", "turn_list", "preset", "version"])
        .collect();
    let positions: Vec<usize> = keys
        .iter()
        .map(|k| {
            json.find(&format!("\"{k}\":"))
                .unwrap_or_else(|| panic!("{k}"))
        })
        .collect();
    assert!(positions.windows(2).all(|w| w[0] < w[1]), "{json}");
    assert!(json.contains("\"sections\":3,") && json.contains("\"completed\":true"));
    assert!(json.contains("\"floor_coverage_pct\":97.5,"), "{json}");
}

#[test]
fn table_prints_quantities_to_four_decimals_counts_and_flags_as_they_are() {
    let table = Metrics {
        tracking_lag_mean_m: 0.123456,
        reversing_events: 7,
        completed: true,
        ..Metrics::default()
    }
    .table();
    let row = |key: &str| {
        table
            .lines()
            .find(|l| l.starts_with(&format!("{key} ")))
            .unwrap()
            .split_whitespace()
            .skip(1)
            .collect::<Vec<_>>()
    };
    assert_eq!(row("tracking_lag_mean_m"), ["0.1235", "m"]);
    assert_eq!(row("reversing_events"), ["7"]);
    assert_eq!(row("completed"), ["true"]);
    assert_eq!(table.lines().count(), 1 + METRICS.len());
}

#[test]
fn every_metric_has_a_definition_a_unit_suffix_and_a_group_in_display_order() {
    for m in METRICS {
        assert!(m.definition().len() > 20, "{}", m.key);
        assert!(!m.definition().starts_with(' '), "{}", m.key);
        let suffix = match m.unit {
            "m" => "_m",
            "rad" => "_rad",
            "s" => "_s",
            "%" => "_pct",
            "m/s" => "_mps",
            "m/s^3" => "_mps3",
            "rad/s^3" => "_radps3",
            "" => "",
            other => panic!("{}: unit {other}", m.key),
        };
        assert!(m.key.ends_with(suffix), "{} in {}", m.key, m.unit);
    }
    // Groups appear as contiguous blocks in MetricGroup::ALL's order.
    let order: Vec<usize> = METRICS
        .iter()
        .map(|m| MetricGroup::ALL.iter().position(|g| *g == m.group).unwrap())
        .collect();
    assert!(order.windows(2).all(|w| w[0] <= w[1]), "{order:?}");
    let higher: Vec<&str> = METRICS
        .iter()
        .filter(|m| m.better == Better::Higher)
        .map(|m| m.key)
        .collect();
    assert_eq!(
        higher,
        [
            "path_progress_pct",
            "floor_coverage_pct",
            "plan_coverage_pct",
            "completed"
        ]
    );
}

#[test]
fn percentile_is_the_nearest_rank() {
    let values: Vec<f64> = (1..=20).rev().map(f64::from).collect();
    // ceil(0.95 * 20) = 19th smallest.
    assert_eq!(percentile(values.clone(), 95.0), 19.0);
    assert_eq!(percentile(values.clone(), 100.0), 20.0);
    assert_eq!(percentile(values, 1.0), 1.0);
    assert_eq!(percentile(Vec::new(), 95.0), 0.0);
}

#[test]
fn percentile_by_radix_selection_is_the_sorted_values_nearest_rank() {
    use rand::{Rng, SeedableRng};
    // Signed and absolute values over many magnitudes, clustered ones (one bucket of the
    // radix), ties, signed zeros, infinities and NaNs of either sign: the k-th of the values
    // sorted by `total_cmp`, to the bit.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for n in [1usize, 2, 3, 10, 100, 5000] {
        for kind in 0..4 {
            let values: Vec<f64> = (0..n)
                .map(|_| match kind {
                    0 => rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-12..4)),
                    1 => 0.25 + rng.random_range(0.0..1e-9),
                    2 => f64::from(rng.random_range(-3..3)) * 0.5,
                    _ => [
                        0.0,
                        -0.0,
                        f64::INFINITY,
                        f64::NEG_INFINITY,
                        f64::NAN,
                        -f64::NAN,
                        1.0,
                    ][rng.random_range(0..7)],
                })
                .collect();
            let mut sorted = values.clone();
            sorted.sort_by(f64::total_cmp);
            for pct in [0.0, 1.0, 50.0, 95.0, 99.0, 100.0] {
                let rank = ((pct / 100.0) * n as f64).ceil() as usize;
                let expected = sorted[rank.clamp(1, n) - 1];
                let got = percentile(values.clone(), pct);
                assert_eq!(
                    got.to_bits(),
                    expected.to_bits(),
                    "n {n}, kind {kind}, {pct} %"
                );
            }
        }
    }
}

#[test]
fn path_length_sums_the_segments_and_driven_length_the_samples() {
    let path = [
        Pose2::new(0.0, 0.0, 0.0),
        Pose2::new(3.0, 4.0, 0.0),
        Pose2::new(3.0, 4.0, 1.0),
        Pose2::new(3.0, 6.0, 0.0),
    ];
    let trace = Trace {
        plant: vec![sample(0, 0.0, 0.0, 0.0, 0.0), sample(1, 6.0, 8.0, 0.0, 0.0)],
        ..Trace::default()
    };
    let m = metrics(&trace, &path);
    assert_eq!(m.path_length_m, 7.0);
    assert_eq!(m.driven_length_m, 10.0);
}

#[test]
fn metric_keys_name_their_entries_and_an_unknown_name_lists_the_valid_ones() {
    for (i, info) in METRICS.iter().enumerate() {
        assert_eq!(info.id as usize, i, "{}", info.key);
        assert_eq!(info.id.info().key, info.key);
        assert_eq!(info.key.parse::<MetricKey>(), Ok(info.id));
    }
    let err = "floor_coverage"
        .parse::<MetricKey>()
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("\"floor_coverage\" is not a metric (the metrics: path_deviation_rms_m, ")
            && err.contains("floor_coverage_pct")
            && err.ends_with("diverged_at_s)"),
        "{err}"
    );
}

#[test]
fn plan_coverage_without_a_plan_is_not_applicable_rather_than_zero() {
    let metrics = Metrics {
        plan_coverage_pct: None,
        ..Metrics::default()
    };
    let value = MetricKey::plan_coverage_pct.info().of(&metrics);
    assert_eq!(value, MetricValue::NotApplicable);
    assert_eq!(value.text(), "n/a");
    assert!(value.as_f64().is_nan());
    let json = serde_json::to_value(&metrics).unwrap();
    assert!(json["plan_coverage_pct"].is_null(), "{json}");
    assert!(
        metrics
            .table()
            .lines()
            .any(|l| l.starts_with("plan_coverage_pct") && l.contains(" n/a ")),
        "{}",
        metrics.table()
    );
    // With a plan, a number as before.
    let planned = Metrics {
        plan_coverage_pct: Some(97.5),
        ..Metrics::default()
    };
    assert_eq!(
        serde_json::to_value(&planned).unwrap()["plan_coverage_pct"],
        97.5
    );
}

/// Metrics whose every field differs from the default: each metric a distinct value of its
/// kind, a turn in the list, n/a where a logged run has it.
fn distinct_metrics() -> Metrics {
    let mut m = Metrics {
        diverged_reason: "why".to_owned(),
        turn_list: vec![TurnReport {
            section: 3,
            start_s: 1.5,
            planned_s: 2.25,
            yaw_change_rad: -FRAC_PI_2,
            overshoot_rad: 0.125,
            settle_s: Some(3.0),
            rate_reversals: 2,
            drift_m: 0.0625,
        }],
        preset: "p".to_owned(),
        version: "v".to_owned(),
        ..Metrics::default()
    };
    for (k, info) in METRICS.iter().enumerate() {
        let value = match info.of(&Metrics::default()) {
            MetricValue::Count(_) => MetricValue::Count(k as u64 + 1),
            MetricValue::Flag(_) => MetricValue::Flag(k % 2 == 0),
            _ => MetricValue::Real(k as f64 + 0.1 / (k as f64 + 1.0)),
        };
        info.set(&mut m, value).unwrap();
    }
    m
}

#[test]
fn metrics_json_reads_back_to_the_same_metrics_with_not_applicable_kept() {
    let full = distinct_metrics();
    let mut logged = full.clone();
    for key in not_observed(crate::trace::Origin::Logged { target: false }) {
        key.info()
            .set(&mut logged, MetricValue::NotApplicable)
            .unwrap();
    }
    logged.plan_coverage_pct = None;
    for m in [full, logged] {
        let text = serde_json::to_string(&m).unwrap();
        let back: Metrics = serde_json::from_str(&text).unwrap();
        for info in METRICS {
            assert_eq!(info.of(&back), info.of(&m), "{}", info.key);
        }
        assert_eq!(back.turn_list, m.turn_list);
        assert_eq!(
            (&back.diverged_reason, &back.preset, &back.version),
            (&m.diverged_reason, &m.preset, &m.version)
        );
        assert_eq!(serde_json::to_string(&back).unwrap(), text);
    }
}

#[test]
fn a_metrics_json_missing_a_key_or_with_a_value_of_the_wrong_kind_names_it() {
    let mut json = serde_json::to_value(distinct_metrics()).unwrap();
    json["turns"] = serde_json::json!(1.5);
    let err = serde_json::from_value::<Metrics>(json.clone())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("turns: expected a whole number or null"),
        "{err}"
    );
    json["turns"] = serde_json::json!(2);
    json["completed"] = serde_json::json!(0.5);
    let err = serde_json::from_value::<Metrics>(json.clone())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("completed: expected true, false or null"),
        "{err}"
    );
    json["completed"] = serde_json::json!(true);
    json.as_object_mut().unwrap().remove("jerk_rms_mps3");
    let err = serde_json::from_value::<Metrics>(json.clone())
        .unwrap_err()
        .to_string();
    assert!(err.contains("no \"jerk_rms_mps3\""), "{err}");
    json["jerk_rms_mps3"] = serde_json::json!(1.0);
    json["speed_wobble"] = serde_json::json!(1.0);
    let err = serde_json::from_value::<Metrics>(json)
        .unwrap_err()
        .to_string();
    assert!(err.contains("\"speed_wobble\" is not a metric"), "{err}");
}
