//! Observer of the pipeline: the numbers that say whether a tuning change helped.
//! Every definition is documented on its field and in the README.

/// Per-run metrics, serialised to JSON under exactly these keys.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Metrics {
    pub cross_track_rms_m: f64,
    pub cross_track_max_m: f64,
    pub cross_track_p95_m: f64,
    pub heading_rms_rad: f64,
    pub heading_max_rad: f64,
    pub lag_mean_m: f64,
    pub lag_max_m: f64,
    pub target_speed_max_mps: f64,
    pub speed_max_mps: f64,
    pub speed_overshoot_pct: f64,
    pub reverse_events: u64,
    pub reverse_time_s: f64,
    pub reverse_distance_m: f64,
    pub jerk_rms_mps3: f64,
    pub angular_jerk_rms_radps3: f64,
    pub saturation_pct: f64,
    pub coverage_pct: f64,
    pub overlap_pct: f64,
    pub path_length_m: f64,
    pub driven_length_m: f64,
    pub completion_time_s: f64,
    pub sections: u64,
    pub zero_length_sections: u64,
    pub completed: bool,
    /// Name of the preset file the run came from.
    pub preset: String,
    /// covtune version that produced the numbers.
    pub version: String,
}
