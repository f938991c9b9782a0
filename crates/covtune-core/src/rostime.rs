//! ROS's time arithmetic, to the last bit: the conversions between integer time and float
//! seconds that upstream's nodes perform, so that every `dt` covtune hands a stage is the number
//! that stage's upstream code would have seen.
//!
//! Two libraries, two formulas: roscpp (`ros::Duration`, used by tracking_pid's controller node
//! and mobile_robot_simulator) and genpy (`rospy.Duration`, used by the Python interpolator).

/// Nanoseconds in a second.
const NS_PER_S: i64 = 1_000_000_000;

/// roscpp's `ros::Duration::toSec()` of a duration of `ns` nanoseconds: `sec + 1e-9 * nsec`
/// \[s\]. (Not `ns / 1e9`: 9 ms is 0.009000000000000001 s here, as in roscpp.)
pub fn roscpp_to_sec(ns: i64) -> f64 {
    let (sec, nsec) = (ns.div_euclid(NS_PER_S), ns.rem_euclid(NS_PER_S));
    sec as f64 + 1e-9 * nsec as f64
}

/// genpy's `Duration.to_sec()` of a duration of `ns` nanoseconds: `float(secs) +
/// float(nsecs) / 1e9` \[s\].
pub fn genpy_to_sec(ns: i64) -> f64 {
    let (secs, nsecs) = (ns.div_euclid(NS_PER_S), ns.rem_euclid(NS_PER_S));
    secs as f64 + nsecs as f64 / 1e9
}

/// genpy's `rospy.Duration(seconds)` from a float, in nanoseconds: whole seconds by `int()`,
/// then the fraction times 1e9 truncated by `int()` (durations here are never negative).
/// Durations beyond `i64` nanoseconds (292 years; Python's integers do not overflow) saturate
/// at `i64::MAX`, as do infinities; NaN gives 0.
pub fn genpy_duration_ns(seconds: f64) -> i64 {
    let secs = seconds.trunc();
    let nsecs = ((seconds - secs) * 1e9).trunc();
    // `as` saturates and maps NaN to 0.
    (secs as i64)
        .saturating_mul(NS_PER_S)
        .saturating_add(nsecs as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roscpp_to_sec_adds_the_scaled_nanoseconds_to_the_seconds() {
        // Values worked out with IEEE doubles (Python: float(s) + 1e-9 * float(n)).
        assert_eq!(roscpp_to_sec(50_000_000), 0.05);
        assert_eq!(roscpp_to_sec(100_000_000), 0.1);
        assert_eq!(roscpp_to_sec(9_000_000), 0.009000000000000001);
        assert_ne!(roscpp_to_sec(9_000_000), 9_000_000.0 / 1e9);
        assert_eq!(roscpp_to_sec(2_250_000_000), 2.25);
        // Where a division by 1e6 of microseconds goes wrong: 50 ms.
        assert_ne!(50_000.0 * 1e-6, roscpp_to_sec(50_000_000));
    }

    #[test]
    fn genpy_to_sec_divides_the_nanoseconds_before_adding() {
        assert_eq!(genpy_to_sec(1_140_000_000), 1.1400000000000001);
        assert_ne!(genpy_to_sec(1_140_000_000), 1_140_000_000.0 / 1e9);
        assert_eq!(genpy_to_sec(20_000_000), 0.02);
    }

    #[test]
    fn genpy_duration_truncates_where_rounding_would_not() {
        // 1/7 s = 0.142857142857... s: genpy keeps 142857142 ns, rounding would give ...143.
        assert_eq!(genpy_duration_ns(1.0 / 7.0), 142_857_142);
        assert_eq!(genpy_duration_ns(1.0 / 50.0), 20_000_000);
        assert_eq!(genpy_duration_ns(14.499999999999998), 14_499_999_999);
        assert_eq!(genpy_duration_ns(116.25), 116_250_000_000);
        // A 9.3 m section at 1e-9 m/s (9.3e9 s) would overflow: it saturates.
        assert_eq!(genpy_duration_ns(9.3e9), i64::MAX);
        assert_eq!(genpy_duration_ns(f64::INFINITY), i64::MAX);
        assert_eq!(genpy_duration_ns(f64::NAN), 0);
    }
}
