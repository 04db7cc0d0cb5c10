//! The time grid of a mission: node ranges of its windows. Node counts from its `grid`, the
//! discretization of the lossless dynamics itself ([`Step`], [`Scheme`]) and the grid's times
//! are runtime's (`runtime::lossless::step`), shared with emitted solvers.

use crate::ir::{Discretization, Window};

pub use runtime::lossless::step::{in_window, node_count, node_time, seconds, Scheme, Step};

/// The scheme a mission's `discretization` names (trapezoid by default).
pub fn scheme(d: Option<Discretization>) -> Scheme {
    match d {
        None | Some(Discretization::Trapezoid) => Scheme::Trapezoid,
        Some(Discretization::Foh) => Scheme::Foh,
        Some(Discretization::Zoh) => Scheme::Zoh,
    }
}

/// The node range `a..=b` of a window (empty as `None`).
pub fn window_nodes(w: Window, nodes: usize, tf: f64) -> Option<(usize, usize)> {
    let ks: Vec<usize> = (0..nodes).filter(|&k| in_window(w, k, nodes, tf)).collect();
    Some((*ks.first()?, *ks.last()?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{Grid, TimePoint};

    #[test]
    fn step_grid_and_windows() {
        assert_eq!(node_count(Grid::Step(1.0), 78.0), 79);
        assert_eq!(node_count(Grid::Step(1.0), 78.4), 79);
        assert_eq!(node_count(Grid::Nodes(60), 78.4), 60);
        let w = Window {
            start: TimePoint::Fraction(0.0),
            end: TimePoint::Fraction(0.5),
        };
        assert_eq!(window_nodes(w, 11, 10.0), Some((0, 5)));
        let w = Window {
            start: TimePoint::Seconds(2.5),
            end: TimePoint::Seconds(7.0),
        };
        assert_eq!(window_nodes(w, 11, 10.0), Some((3, 7)));
    }
}
