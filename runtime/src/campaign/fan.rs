//! The trajectory fan's data: which runs keep their flown path in their record, and the
//! downsampled side view they keep.
//!
//! The fan must be the same picture for an unsharded campaign and for its shards merged, so
//! which runs are in it depends only on the run index and the campaign's run count (every
//! ⌈runs / [`FAN_RUNS`]⌉-th run from run 0, never on the seed, the shard or the job count), and
//! each kept path is in the record itself (`Record::side_view`). The side view projects
//! positions on one horizontal direction shared by every run — the nominal reference's, from
//! its landing point towards its start (`plot_successive::downrange_direction`, as the
//! reference-vs-flown plot of `descent simulate` draws it) — against the altitude axis.

use crate::plot_successive::downrange_direction;

/// At most this many runs are drawn in the fan.
pub const FAN_RUNS: u64 = 50;

/// Points kept per side view (the first and last flown positions among them).
pub const SIDE_VIEW_POINTS: usize = 60;

/// Whether run `run` of a campaign of `runs` runs keeps its side view: every
/// ⌈runs / [`FAN_RUNS`]⌉-th run, from run 0.
pub fn in_fan(run: u64, runs: u64) -> bool {
    run.is_multiple_of(runs.div_ceil(FAN_RUNS).max(1))
}

/// A side view: positions (mission frame, m) → (downrange along `direction`, altitude).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideView {
    /// Unit horizontal direction.
    pub direction: [f64; 3],
    /// Index of the altitude axis (0..=2).
    pub up: usize,
}

impl SideView {
    /// The side view of a reference trajectory's positions: downrange from its last position
    /// towards its first (the first horizontal axis when it starts above its end).
    pub fn of_reference(positions: &[[f64; 3]], up: usize) -> SideView {
        let up = up.min(2);
        SideView {
            direction: downrange_direction(positions, up),
            up,
        }
    }

    /// (downrange, altitude) of every position.
    pub fn project(&self, positions: &[[f64; 3]]) -> Vec<[f64; 2]> {
        let e = self.direction;
        positions
            .iter()
            .map(|p| [p[0] * e[0] + p[1] * e[1] + p[2] * e[2], p[self.up]])
            .collect()
    }

    /// The projection of at most `points` positions evenly spaced in index, the first and the
    /// last always among them; points with a non-finite coordinate are left out.
    pub fn downsampled(&self, positions: &[[f64; 3]], points: usize) -> Vec<[f64; 2]> {
        let finite: Vec<[f64; 3]> = positions
            .iter()
            .copied()
            .filter(|p| p.iter().all(|c| c.is_finite()))
            .collect();
        self.project(&downsample(&finite, points))
    }
}

/// At most `points` of `items`, evenly spaced in index (⌊k (n − 1) / (points − 1)⌉ for
/// k = 0 … points − 1), the first and the last among them; all of them when there are few.
pub fn downsample<T: Copy>(items: &[T], points: usize) -> Vec<T> {
    let n = items.len();
    if n <= points || points < 2 {
        return if points == 0 {
            Vec::new()
        } else if points == 1 && n > 1 {
            vec![items[0]]
        } else {
            items.to_vec()
        };
    }
    (0..points)
        .map(|k| items[(k * (n - 1) + (points - 1) / 2) / (points - 1)])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fan_runs_are_every_stride_th_run_whatever_the_split() {
        // 500 runs: every 10th, 50 of them; 6 runs: all; 120 runs: every 3rd, 40 of them.
        let members = |runs: u64| (0..runs).filter(|&r| in_fan(r, runs)).collect::<Vec<_>>();
        let m = members(500);
        assert_eq!(m.len(), 50);
        assert!(m.iter().enumerate().all(|(i, &r)| r == 10 * i as u64));
        assert_eq!(members(6), (0..6).collect::<Vec<_>>());
        assert_eq!(members(120).len(), 40);
        assert_eq!(members(50).len(), 50);
        assert_eq!(members(51).len(), 26);
        assert!((1..2000).all(|runs| members(runs).len() as u64 <= FAN_RUNS));
    }

    #[test]
    fn downsampling_keeps_the_ends_and_spaces_evenly() {
        let v: Vec<usize> = (0..1000).collect();
        let d = downsample(&v, 60);
        assert_eq!(d.len(), 60);
        assert_eq!((d[0], d[59]), (0, 999));
        // Spacing 999/59 = 16.93: every gap 16 or 17.
        assert!(
            d.windows(2).all(|w| (16..=17).contains(&(w[1] - w[0]))),
            "{d:?}"
        );
        assert_eq!(downsample(&v[..5], 60), vec![0, 1, 2, 3, 4]);
        assert_eq!(downsample(&v, 2), vec![0, 999]);
        assert_eq!(downsample(&v, 1), vec![0]);
        assert!(downsample(&v, 0).is_empty());
    }

    #[test]
    fn the_side_view_is_downrange_from_the_landing_point_against_altitude() {
        // Fig. 7's frame: up = x, the start 2000 m along z from the target: downrange = z.
        let reference = [[1500.0, 0.0, 2000.0], [700.0, 0.0, 900.0], [0.0, 0.0, 0.0]];
        let view = SideView::of_reference(&reference, 0);
        assert_eq!(view.direction, [0.0, 0.0, 1.0]);
        assert_eq!(
            view.project(&reference),
            vec![[2000.0, 1500.0], [900.0, 700.0], [0.0, 0.0]]
        );
        // A diagonal start: the distance along the diagonal (3-4-5).
        let view = SideView::of_reference(&[[30.0, 40.0, 100.0], [0.0, 0.0, 0.0]], 2);
        let p = view.project(&[[30.0, 40.0, 100.0], [3.0, -4.0, 7.0]]);
        assert!((p[0][0] - 50.0).abs() < 1e-12 && p[0][1] == 100.0);
        assert!((p[1][0] - (0.6 * 3.0 - 0.8 * 4.0)).abs() < 1e-12 && p[1][1] == 7.0);
        // Non-finite positions are dropped before downsampling.
        let d = view.downsampled(&[[0.0; 3], [f64::NAN, 0.0, 0.0], [30.0, 40.0, 1.0]], 60);
        assert_eq!(d.len(), 2);
    }
}
