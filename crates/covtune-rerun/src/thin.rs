//! Thinning for a live viewer: a run's ticks and series cut to buckets of simulated time, of
//! which [`Recorder::log_ticks_thinned`] keeps each scalar series' smallest and largest value
//! and the poses' last tick.
//!
//! [`Recorder::log_ticks_thinned`]: crate::Recorder::log_ticks_thinned

use covtune_core::trace::TickRecord;

/// The bucket of simulated time `t_s` \[s\] falls in, buckets `bucket_s` long from t = 0.
fn bucket_of(t_s: f64, bucket_s: f64) -> i64 {
    (t_s / bucket_s).floor() as i64
}

/// Indices of the last of `ticks` (in time order) in each bucket of `bucket_s` \[s\] of
/// simulated time from t = 0; every index when `bucket_s` is not positive.
pub fn last_per_bucket(ticks: &[TickRecord], bucket_s: f64) -> impl Iterator<Item = usize> + '_ {
    (0..ticks.len()).filter(move |&i| {
        bucket_s.is_nan()
            || bucket_s <= 0.0
            || ticks.get(i + 1).is_none_or(|next| {
                bucket_of(next.t_s, bucket_s) != bucket_of(ticks[i].t_s, bucket_s)
            })
    })
}

/// A series (`t` in time order \[s\], `v`) thinned to buckets of `bucket_s` \[s\] from t = 0:
/// of each bucket, the sample with the smallest value and the one with the largest, in time
/// order (one sample where they are the same; the first of equal values). Unchanged when
/// `bucket_s` is not positive.
pub fn min_max_per_bucket(t: &[f64], v: &[f64], bucket_s: f64) -> (Vec<f64>, Vec<f64>) {
    if bucket_s.is_nan() || bucket_s <= 0.0 {
        return (t.to_vec(), v.to_vec());
    }
    let mut kept = Vec::new();
    let mut start = 0;
    while start < t.len() {
        let bucket = bucket_of(t[start], bucket_s);
        let end = (start..t.len())
            .find(|&i| bucket_of(t[i], bucket_s) != bucket)
            .unwrap_or(t.len());
        let (mut lo, mut hi) = (start, start);
        for i in start..end {
            if v[i] < v[lo] {
                lo = i;
            }
            if v[i] > v[hi] {
                hi = i;
            }
        }
        kept.push(lo.min(hi));
        if lo != hi {
            kept.push(lo.max(hi));
        }
        start = end;
    }
    kept.into_iter().map(|i| (t[i], v[i])).unzip()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_max_thinning_keeps_each_buckets_extremes_in_time_order() {
        // Buckets of 1 s: [0, 1) holds 0.0..0.9, [1, 2) 1.0..1.4, [2, 3) 2.5 alone.
        let t = [0.0, 0.3, 0.6, 0.9, 1.0, 1.2, 1.4, 2.5];
        let v = [5.0, 9.0, -2.0, 1.0, 3.0, 3.0, 3.0, 7.0];
        let (tt, vv) = min_max_per_bucket(&t, &v, 1.0);
        // Bucket 0: max 9 at 0.3, then min -2 at 0.6; bucket 1: flat, its first sample once;
        // bucket 2: its only sample.
        assert_eq!(tt, [0.3, 0.6, 1.0, 2.5]);
        assert_eq!(vv, [9.0, -2.0, 3.0, 7.0]);
        // A minimum before the maximum stays before it.
        let (tt, vv) = min_max_per_bucket(&[0.1, 0.2, 0.3], &[1.0, -1.0, 4.0], 1.0);
        assert_eq!((tt, vv), (vec![0.2, 0.3], vec![-1.0, 4.0]));
        // Not positive: unchanged.
        assert_eq!(min_max_per_bucket(&t, &v, 0.0), (t.to_vec(), v.to_vec()));
    }

    #[test]
    fn min_max_thinning_never_keeps_more_than_two_samples_a_bucket_and_keeps_the_range() {
        for bucket_s in [0.05, 0.1, 0.25, 1.0, 7.0] {
            let t: Vec<f64> = (0..2000).map(|i| i as f64 * 0.02).collect();
            let v: Vec<f64> = t
                .iter()
                .map(|t| (t * 3.0).sin() + 0.1 * (t * 40.0).cos())
                .collect();
            let (tt, vv) = min_max_per_bucket(&t, &v, bucket_s);
            let buckets = (t[t.len() - 1] / bucket_s).floor() as usize + 1;
            assert!(
                vv.len() <= 2 * buckets,
                "{bucket_s}: {} > 2 x {buckets}",
                vv.len()
            );
            assert!(tt.windows(2).all(|w| w[0] < w[1]), "{bucket_s}: time order");
            let max = |x: &[f64]| x.iter().copied().fold(f64::MIN, f64::max);
            let min = |x: &[f64]| x.iter().copied().fold(f64::MAX, f64::min);
            assert_eq!((min(&vv), max(&vv)), (min(&v), max(&v)), "{bucket_s}");
        }
    }

    #[test]
    fn last_per_bucket_keeps_each_buckets_last_tick() {
        let ticks: Vec<TickRecord> = [0.0, 0.4, 0.8, 1.2, 1.6, 2.0, 3.5]
            .into_iter()
            .map(|t_s| TickRecord {
                t_s,
                ..TickRecord::default()
            })
            .collect();
        let kept: Vec<usize> = last_per_bucket(&ticks, 1.0).collect();
        // [0, 1): 0.8; [1, 2): 1.6; [2, 3): 2.0; [3, 4): 3.5.
        assert_eq!(kept, [2, 4, 5, 6]);
        assert_eq!(last_per_bucket(&ticks, 0.0).count(), ticks.len());
    }
}
