//! `--plot PATH.svg` for a general (successive-convexification) solution: two trajectory views
//! drawn to scale — the side view (downrange vs altitude) and the top view (the two horizontal
//! axes) — with the inertial thrust vector drawn as an arrow at the nodes, then a grid of
//! time-history panels (throttle, tilt, gimbal, angular rate, mass, speed: whatever the caller
//! hands over), each with its limits as dashed lines. When the caller hands over the wind at
//! the nodes, the top view draws it too, as arrows of their own colour and scale.
//!
//! Data only: positions and thrust in the inertial frame of the mission (`up` is the index of
//! the altitude axis), panel values already in their display units (degrees for angles). The
//! angle helpers below are what the caller uses to derive tilt and gimbal angles.

use crate::plot::{draw_err, points, range, time_panel, PlotError, BOUND, CONE, SERIES};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;
use std::path::Path;

/// Thrust arrows (inertial T, pointing opposite to the exhaust).
const ARROW: RGBColor = RGBColor(44, 160, 44);
/// Wind arrows (the velocity of the air, where it blows to).
const WIND: RGBColor = RGBColor(148, 103, 189);
/// At most this many thrust arrows per view (every k-th node, always the last).
const MAX_ARROWS: usize = 26;
/// At most this many wind arrows (the wind changes slowly; fewer keep the track readable).
const MAX_WIND_ARROWS: usize = 13;
/// The longest arrow, as a fraction of the side view's larger extent.
const ARROW_FRACTION: f64 = 0.12;

/// The figure of a solution: node-wise data, one entry per node.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrajectoryFigure {
    pub title: Option<String>,
    /// Node times.
    pub t: Vec<f64>,
    /// Unit label of time ("s", or "UT" for a nondimensional mission).
    pub time_unit: String,
    /// Unit label of length.
    pub length_unit: String,
    /// Inertial position at each node.
    pub position: Vec<[f64; 3]>,
    /// Inertial thrust at each node (empty: no arrows).
    pub thrust: Vec<[f64; 3]>,
    /// Inertial wind velocity at each node (empty: no wind arrows), in the length unit per
    /// time unit; drawn in the top view, its strongest at the thrust arrows' longest length.
    pub wind: Vec<[f64; 3]>,
    /// Index of the altitude axis (the mission's `frame up`).
    pub up: usize,
    /// Time-history panels, drawn three to a row after the two views.
    pub panels: Vec<TimePanel>,
    /// Glide-slope cones, drawn in the side view as the two edges in its plane.
    pub glide_slopes: Vec<GlideSlope>,
}

/// A glide-slope cone: altitude above `apex` ≥ tan(angle) · horizontal distance from it
/// (Açıkmeşe & Ploen 2007, Eq. 7). In the side view its edges are the cone's intersection with
/// the view's vertical plane through the apex; a trajectory with crossrange motion stays above
/// them by more than the constraint's margin.
#[derive(Debug, Clone, PartialEq)]
pub struct GlideSlope {
    /// Inertial position of the apex.
    pub apex: [f64; 3],
    /// Angle from the horizontal, rad.
    pub angle: f64,
    pub label: String,
}

/// One `value vs t` panel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TimePanel {
    pub caption: String,
    /// Axis label with its unit, e.g. `tilt [deg]`.
    pub y_desc: String,
    /// One value per node.
    pub values: Vec<f64>,
    /// Limit lines (label, value), drawn dashed.
    pub limits: Vec<(String, f64)>,
}

/// `v` rotated from body to inertial by the unit quaternion `q = [w, x, y, z]` (scalar first;
/// `q` is normalized first): v + 2w (u × v) + 2 u × (u × v) with u the vector part.
pub fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if n <= 0.0 || n.is_nan() {
        return [f64::NAN; 3];
    }
    let [w, x, y, z] = q.map(|c| c / n);
    let u = [x, y, z];
    let uv = cross(u, v);
    let uuv = cross(u, uv);
    [0, 1, 2].map(|i| v[i] + 2.0 * (w * uv[i] + uuv[i]))
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Tilt, rad: the angle between the body axis `up` (the thrust axis of the prelude's
/// `rigid_body`) and the inertial axis `up`, for q body → inertial, scalar first. The `up`
/// component of R(q)e_up is 1 − 2‖u⊥‖² = cos(tilt), u⊥ the vector part without component
/// `up`, so tilt = 2·asin(‖u⊥‖) (Szmuk & Açıkmeşe 2018, Eq. 9; q normalized first).
pub fn tilt_angle(q: [f64; 4], up: usize) -> f64 {
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if n <= 0.0 || n.is_nan() || up > 2 {
        return f64::NAN;
    }
    let perp = (0..3)
        .filter(|&i| i != up)
        .map(|i| (q[i + 1] / n).powi(2))
        .sum::<f64>()
        .sqrt();
    2.0 * perp.min(1.0).asin()
}

/// The angle, rad, between `v` and the coordinate axis `axis`: the gimbal angle for body-frame
/// thrust (Szmuk & Açıkmeşe 2018, Eq. 8), the pointing angle for inertial thrust (Açıkmeşe &
/// Ploen 2007, Eq. 34). NaN for a zero vector.
pub fn angle_from_axis(v: [f64; 3], axis: usize) -> f64 {
    let n = v.iter().map(|c| c * c).sum::<f64>().sqrt();
    if n <= 0.0 || n.is_nan() || axis > 2 {
        return f64::NAN;
    }
    (v[axis] / n).clamp(-1.0, 1.0).acos()
}

/// A 2-D view: points, arrows from each point (same scale in x and y), axis labels.
struct View {
    caption: String,
    x_desc: String,
    y_desc: String,
    points: Vec<(f64, f64)>,
    /// (tail, tip) of each arrow.
    arrows: Vec<((f64, f64), (f64, f64))>,
    /// (tail, tip) of each wind arrow.
    wind: Vec<((f64, f64), (f64, f64))>,
    /// Cone edges from (apex, slope, label).
    cones: Vec<((f64, f64), f64, String)>,
}

/// The two horizontal axes (in index order) for the altitude axis `up`.
pub fn horizontal_axes(up: usize) -> [usize; 2] {
    match up {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    }
}

/// The unit horizontal direction of the side view: from the landing point (last node) to the
/// start (first node); the first horizontal axis when the start is right above the target.
pub(crate) fn downrange_direction(pos: &[[f64; 3]], up: usize) -> [f64; 3] {
    let [h1, h2] = horizontal_axes(up);
    let mut d = [0.0; 3];
    if let (Some(a), Some(b)) = (pos.first(), pos.last()) {
        d[h1] = a[h1] - b[h1];
        d[h2] = a[h2] - b[h2];
    }
    let n = (d[h1] * d[h1] + d[h2] * d[h2]).sqrt();
    if n > 0.0 && n.is_finite() {
        d.map(|c| c / n)
    } else {
        let mut e = [0.0; 3];
        e[h1] = 1.0;
        e
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

/// Side and top views with arrows of length `ARROW_FRACTION` × (side view extent) at the
/// largest thrust.
fn views(fig: &TrajectoryFigure) -> [View; 2] {
    let up = fig.up.min(2);
    let [h1, h2] = horizontal_axes(up);
    let e = downrange_direction(&fig.position, up);
    let side_of = |p: [f64; 3]| (dot(p, e), p[up]);
    let top_of = |p: [f64; 3]| (p[h1], p[h2]);
    let side: Vec<(f64, f64)> = fig.position.iter().map(|&p| side_of(p)).collect();
    let top: Vec<(f64, f64)> = fig.position.iter().map(|&p| top_of(p)).collect();
    let extent = |pts: &[(f64, f64)]| {
        let r = |f: fn(&(f64, f64)) -> f64| {
            let v: Vec<f64> = pts.iter().map(f).filter(|v| v.is_finite()).collect();
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if hi > lo {
                hi - lo
            } else {
                0.0
            }
        };
        r(|p| p.0).max(r(|p| p.1))
    };
    let largest = |vs: &[[f64; 3]]| {
        vs.iter()
            .map(|t| dot(*t, *t).sqrt())
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max)
    };
    let span = extent(&side).max(extent(&top));
    let scale_for = |vs: &[[f64; 3]]| {
        let most = largest(vs);
        if most > 0.0 && span > 0.0 {
            ARROW_FRACTION * span / most
        } else {
            0.0
        }
    };
    // At most `most` arrows of each kind: every k-th node and the last.
    let arrows = |vs: &[[f64; 3]], most: usize, proj: &dyn Fn([f64; 3]) -> (f64, f64)| {
        let scale = scale_for(vs);
        let n = fig.position.len().min(vs.len());
        let stride = n.div_ceil(most).max(1);
        (0..n)
            .filter(|k| k % stride == 0 || *k + 1 == n)
            .filter_map(|k| {
                let p = fig.position[k];
                let tip = [0, 1, 2].map(|i| p[i] + scale * vs[k][i]);
                let (a, b) = (proj(p), proj(tip));
                let ok = [a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite());
                (ok && scale > 0.0).then_some((a, b))
            })
            .collect::<Vec<_>>()
    };
    let lu = &fig.length_unit;
    let side_caption = if fig.thrust.is_empty() {
        "Side view (orange: start, red: end)"
    } else {
        "Side view (arrows: thrust; orange: start, red: end)"
    };
    let top_caption = if largest(&fig.wind) > 0.0 {
        format!(
            "Top view (green: thrust; purple: wind, up to {:.2} {lu}/{}; orange: start, red: end)",
            largest(&fig.wind),
            fig.time_unit
        )
    } else if fig.thrust.is_empty() {
        "Top view (orange: start, red: end)".into()
    } else {
        "Top view (arrows: thrust; orange: start, red: end)".into()
    };
    [
        View {
            caption: side_caption.into(),
            x_desc: format!("downrange [{lu}]"),
            y_desc: format!("altitude {} [{lu}]", AXIS_NAMES[up]),
            points: side,
            arrows: arrows(&fig.thrust, MAX_ARROWS, &side_of),
            wind: Vec::new(),
            cones: fig
                .glide_slopes
                .iter()
                .map(|g| (side_of(g.apex), g.angle.tan(), g.label.clone()))
                .filter(|c| {
                    c.1.is_finite() && c.1 > 0.0 && c.0 .0.is_finite() && c.0 .1.is_finite()
                })
                .collect(),
        },
        View {
            caption: top_caption,
            x_desc: format!("{} [{lu}]", AXIS_NAMES[h1]),
            y_desc: format!("{} [{lu}]", AXIS_NAMES[h2]),
            points: top,
            arrows: arrows(&fig.thrust, MAX_ARROWS, &top_of),
            wind: arrows(&fig.wind, MAX_WIND_ARROWS, &top_of),
            cones: Vec::new(),
        },
    ]
}

/// Widens the shorter of `xr`, `yr` so that one unit is the same number of pixels on both
/// axes of a `w × h` pixel plotting area.
fn equal_scale(xr: Range<f64>, yr: Range<f64>, w: f64, h: f64) -> (Range<f64>, Range<f64>) {
    let (sx, sy) = ((xr.end - xr.start) / w, (yr.end - yr.start) / h);
    let s = sx.max(sy);
    let widen = |r: Range<f64>, px: f64| {
        let c = 0.5 * (r.start + r.end);
        (c - 0.5 * s * px)..(c + 0.5 * s * px)
    };
    (widen(xr, w), widen(yr, h))
}

const MARGIN: u32 = 10;
const X_LABEL: u32 = 40;
const Y_LABEL: u32 = 65;

fn draw_view<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    view: &View,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let area = area
        .titled(&view.caption, ("sans-serif", 18))
        .map_err(draw_err)?;
    let pts: Vec<(f64, f64)> = view
        .points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let all = pts.iter().copied().chain(
        view.arrows
            .iter()
            .chain(&view.wind)
            .flat_map(|a| [a.0, a.1]),
    );
    let (xs, ys): (Vec<f64>, Vec<f64>) = all.unzip();
    let (w, h) = area.dim_in_pixel();
    let pw = (w.saturating_sub(2 * MARGIN + Y_LABEL)).max(1) as f64;
    let ph = (h.saturating_sub(2 * MARGIN + X_LABEL)).max(1) as f64;
    let (xr, yr) = equal_scale(range(xs), range(ys), pw, ph);
    let mut chart = ChartBuilder::on(&area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL)
        .y_label_area_size(Y_LABEL)
        .build_cartesian_2d(xr.clone(), yr.clone())
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc(view.x_desc.as_str())
        .y_desc(view.y_desc.as_str())
        .draw()
        .map_err(draw_err)?;
    for ((ax, ay), slope, _) in &view.cones {
        // Each edge from the apex to where it leaves the plot box.
        for dir in [-1.0, 1.0] {
            let x_end = if dir < 0.0 { xr.start } else { xr.end };
            let dx = (x_end - ax) * dir;
            if dx <= 0.0 {
                continue;
            }
            let mut end = (x_end, ay + slope * dx);
            if end.1 > yr.end {
                end = (ax + dir * (yr.end - ay) / slope, yr.end);
            }
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(*ax, *ay), end],
                    8,
                    5,
                    CONE.stroke_width(2),
                ))
                .map_err(draw_err)?;
        }
    }
    // Each label below its right edge (or the left one, when the apex is at the right end),
    // 70 % of the way out.
    for ((ax, ay), slope, label) in &view.cones {
        let right = xr.end - ax > ax - xr.start;
        let x_end = if right { xr.end } else { xr.start };
        let dx = (x_end - ax).abs().min((yr.end - ay) / slope);
        let dir = if right { 1.0 } else { -1.0 };
        let (x, y) = (ax + dir * 0.7 * dx, ay + slope * 0.7 * dx);
        let style = ("sans-serif", 14).into_font().color(&CONE);
        let style = if right {
            style.pos(Pos::new(HPos::Left, VPos::Top))
        } else {
            style.pos(Pos::new(HPos::Right, VPos::Top))
        };
        chart
            .draw_series(std::iter::once(Text::new(label.clone(), (x, y), style)))
            .map_err(draw_err)?;
    }
    chart
        .draw_series(LineSeries::new(pts.clone(), SERIES.stroke_width(2)))
        .map_err(draw_err)?;
    chart
        .draw_series(pts.iter().map(|&p| Circle::new(p, 2, SERIES.filled())))
        .map_err(draw_err)?;
    // Arrow heads: two barbs of 30 % of the arrow's length, ±25° off its direction (the axes
    // have the same scale, so the angle is the drawn one).
    let arrows = view.arrows.iter().map(|a| (a, ARROW));
    for (&(a, b), colour) in arrows.chain(view.wind.iter().map(|a| (a, WIND))) {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let mut segs = vec![vec![a, b]];
        if dx != 0.0 || dy != 0.0 {
            let (s, c) = 25f64.to_radians().sin_cos();
            for sgn in [-1.0, 1.0] {
                let (rx, ry) = (c * dx - sgn * s * dy, sgn * s * dx + c * dy);
                segs.push(vec![b, (b.0 - 0.3 * rx, b.1 - 0.3 * ry)]);
            }
        }
        chart
            .draw_series(
                segs.into_iter()
                    .map(|s| PathElement::new(s, colour.stroke_width(2))),
            )
            .map_err(draw_err)?;
    }
    if let (Some(&first), Some(&last)) = (pts.first(), pts.last()) {
        chart
            .draw_series([
                Circle::new(first, 5, CONE.filled()),
                Circle::new(last, 5, BOUND.filled()),
            ])
            .map_err(draw_err)?;
    }
    Ok(())
}

/// Panels per row below the views.
const COLUMNS: usize = 3;

/// Draw the figure to `path` (SVG): the two views on top, the time panels below.
pub fn plot_trajectory(path: &Path, fig: &TrajectoryFigure) -> Result<(), PlotError> {
    let n = fig.t.len();
    if fig.position.len() != n {
        return Err(PlotError::Data(format!(
            "position has {} nodes, t has {n}",
            fig.position.len()
        )));
    }
    for (what, vs) in [("thrust", &fig.thrust), ("wind", &fig.wind)] {
        if !vs.is_empty() && vs.len() != n {
            return Err(PlotError::Data(format!(
                "{what} has {} nodes, t has {n}",
                vs.len()
            )));
        }
    }
    for p in &fig.panels {
        if p.values.len() != n {
            return Err(PlotError::Data(format!(
                "panel `{}` has {} values, t has {n}",
                p.caption,
                p.values.len()
            )));
        }
    }
    if !fig.position.iter().any(|p| p.iter().all(|c| c.is_finite())) {
        return Err(PlotError::Data("no finite trajectory point to plot".into()));
    }
    let rows = fig.panels.len().div_ceil(COLUMNS);
    let (width, view_h, row_h) = (1500u32, 560u32, 320u32);
    let title_h = if fig.title.is_some() { 40 } else { 0 };
    let height = title_h + view_h + row_h * rows as u32;
    let root = SVGBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let root = match &fig.title {
        Some(t) => root.titled(t, ("sans-serif", 22)).map_err(draw_err)?,
        None => root,
    };
    let (top, bottom) = root.split_vertically(view_h);
    let halves = top.split_evenly((1, 2));
    for (area, view) in halves.iter().zip(views(fig).iter()) {
        draw_view(area, view)?;
    }
    if rows > 0 {
        let cells = bottom.split_evenly((rows, COLUMNS));
        let x_desc = format!("t [{}]", fig.time_unit);
        for (area, p) in cells.iter().zip(&fig.panels) {
            time_panel(
                area,
                &p.caption,
                &x_desc,
                &p.y_desc,
                &points(&fig.t, &p.values),
                &p.limits,
            )?;
        }
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const DEG: f64 = std::f64::consts::PI / 180.0;

    /// A rotation by `angle` about the unit `axis`, scalar first.
    fn quat(axis: [f64; 3], angle: f64) -> [f64; 4] {
        let (s, c) = (0.5 * angle).sin_cos();
        [c, s * axis[0], s * axis[1], s * axis[2]]
    }

    #[test]
    fn tilt_of_known_rotations() {
        // Up = x: a pitch (about z) or yaw (about y) of θ tilts the body x axis by θ; a roll
        // about the thrust axis itself does not tilt it.
        for theta in [0.0, 10.0, 45.0, 90.0, 135.0] {
            let th = theta * DEG;
            assert!((tilt_angle(quat([0.0, 0.0, 1.0], th), 0) - th).abs() < 1e-12);
            assert!((tilt_angle(quat([0.0, 1.0, 0.0], th), 0) - th).abs() < 1e-12);
            assert!(tilt_angle(quat([1.0, 0.0, 0.0], th), 0).abs() < 1e-12);
            // Up = z: a rotation about z is a roll, about x a tilt.
            assert!(tilt_angle(quat([0.0, 0.0, 1.0], th), 2).abs() < 1e-12);
            assert!((tilt_angle(quat([1.0, 0.0, 0.0], th), 2) - th).abs() < 1e-12);
        }
        // Against the rotated axis itself, for an arbitrary (unnormalized) quaternion.
        let q = [0.9, 0.2, -0.3, 0.4];
        let bx = rotate(q, [1.0, 0.0, 0.0]);
        assert!((tilt_angle(q, 0) - bx[0].acos()).abs() < 1e-12);
        let bz = rotate(q, [0.0, 0.0, 1.0]);
        assert!((tilt_angle(q, 2) - bz[2].acos()).abs() < 1e-12);
        assert!(tilt_angle([0.0; 4], 0).is_nan());
    }

    #[test]
    fn rotate_matches_the_rotation_matrix() {
        // 90° about z takes x to y.
        let r = rotate(quat([0.0, 0.0, 1.0], 90.0 * DEG), [1.0, 0.0, 0.0]);
        assert!((r[0]).abs() < 1e-12 && (r[1] - 1.0).abs() < 1e-12 && r[2].abs() < 1e-12);
        // Lengths are kept.
        let v = rotate([0.3, -0.5, 0.1, 0.7], [1.0, 2.0, -3.0]);
        assert!((dot(v, v) - 14.0).abs() < 1e-12);
    }

    #[test]
    fn gimbal_of_known_vectors() {
        let t = [(20.0 * DEG).cos(), 0.0, (20.0 * DEG).sin()];
        assert!((angle_from_axis(t.map(|c| 3.0 * c), 0) - 20.0 * DEG).abs() < 1e-12);
        assert!((angle_from_axis([0.0, 1.0, 0.0], 0) - 90.0 * DEG).abs() < 1e-12);
        assert!((angle_from_axis([0.0, 0.0, -2.0], 2) - 180.0 * DEG).abs() < 1e-12);
        assert!(angle_from_axis([0.0; 3], 0).is_nan());
    }

    #[test]
    fn equal_scale_gives_the_same_units_per_pixel() {
        let (x, y) = equal_scale(0.0..10.0, 0.0..1.0, 200.0, 100.0);
        assert!(((x.end - x.start) / 200.0 - (y.end - y.start) / 100.0).abs() < 1e-12);
        assert_eq!(x, 0.0..10.0);
        assert!((y.start + 2.0).abs() < 1e-12 && (y.end - 3.0).abs() < 1e-12);
    }

    fn sample() -> TrajectoryFigure {
        let n = 21;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.15).collect();
        let s: Vec<f64> = t.iter().map(|t| 1.0 - t / 3.0).collect();
        TrajectoryFigure {
            title: Some("sample".into()),
            time_unit: "UT".into(),
            length_unit: "UL".into(),
            position: s.iter().map(|s| [4.0 * s, 4.0 * s * s, 0.0]).collect(),
            thrust: s.iter().map(|s| [2.0 + s, -s, 0.1]).collect(),
            wind: Vec::new(),
            up: 0,
            glide_slopes: vec![GlideSlope {
                apex: [0.0; 3],
                angle: 20f64.to_radians(),
                label: "glide slope 20°".into(),
            }],
            panels: vec![
                TimePanel {
                    caption: "Thrust magnitude".into(),
                    y_desc: "‖T‖".into(),
                    values: s.iter().map(|s| 2.0 + s).collect(),
                    limits: vec![("min".into(), 0.3), ("max".into(), 5.0)],
                },
                TimePanel {
                    caption: "Tilt angle".into(),
                    y_desc: "tilt [deg]".into(),
                    values: s.iter().map(|s| 40.0 * s).collect(),
                    limits: Vec::new(),
                },
            ],
            t,
        }
    }

    #[test]
    fn writes_an_svg_with_views_and_panels() {
        let dir = std::env::temp_dir().join(format!("descent-plot-scvx-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("scvx.svg");
        plot_trajectory(&path, &sample()).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        for word in [
            "Side view",
            "Top view",
            "Thrust magnitude",
            "Tilt angle",
            "t [UT]",
        ] {
            assert!(svg.contains(word), "{word}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn inconsistent_data_is_an_error() {
        let p = std::env::temp_dir().join("descent-never-written-scvx.svg");
        let mut f = sample();
        f.panels[1].values.pop();
        assert!(matches!(plot_trajectory(&p, &f), Err(PlotError::Data(_))));
        let mut f = sample();
        f.thrust.pop();
        assert!(matches!(plot_trajectory(&p, &f), Err(PlotError::Data(_))));
        let mut f = sample();
        f.position = vec![[f64::NAN; 3]; f.t.len()];
        assert!(matches!(plot_trajectory(&p, &f), Err(PlotError::Data(_))));
        let missing = Path::new("/nonexistent-descent-dir/x.svg");
        assert!(plot_trajectory(missing, &sample()).is_err());
    }

    /// Wind arrows only in the top view, along the wind's horizontal part, the strongest as
    /// long as the longest thrust arrow would be (ARROW_FRACTION of the larger extent, 4 UL);
    /// the caption names the strongest wind; a wind of the wrong length is an error.
    #[test]
    fn wind_arrows_are_drawn_in_the_top_view() {
        let mut f = sample();
        f.wind = f.t.iter().map(|t| [5.0, 0.3 + 0.1 * t, -0.4]).collect();
        let [side, top] = views(&f);
        assert!(side.wind.is_empty());
        // Every second node of 21 (at most 13 wind arrows), the last included.
        assert_eq!(top.wind.len(), 11);
        let longest = top
            .wind
            .iter()
            .map(|(a, b)| ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt())
            .fold(0.0, f64::max);
        // Up 0: the top view is (y, z) = (0.3 + 0.1 t, −0.4) of a largest ‖W‖ at t = 3.
        let strongest = (25.0_f64 + 0.6 * 0.6 + 0.16).sqrt();
        let want = ARROW_FRACTION * 4.0 * (0.36_f64 + 0.16).sqrt() / strongest;
        assert!((longest - want).abs() < 1e-12, "{longest} vs {want}");
        for (a, b) in &top.wind {
            assert!(b.1 < a.1, "the wind's z is negative");
        }
        assert!(
            top.caption.contains("wind, up to 5.05 UL/UT"),
            "{}",
            top.caption
        );
        let dir = std::env::temp_dir().join(format!("descent-plot-wind-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("wind.svg");
        plot_trajectory(&path, &f).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.contains("purple: wind"));
        std::fs::remove_dir_all(&dir).unwrap();
        f.wind.pop();
        assert!(matches!(
            plot_trajectory(&path, &f),
            Err(PlotError::Data(_))
        ));
    }

    #[test]
    fn arrows_follow_the_thrust_and_skip_nodes() {
        let f = sample();
        let [side, top] = views(&f);
        // Every node up to 26 arrows, the last included.
        assert_eq!(side.arrows.len(), 21);
        assert_eq!(top.arrows.len(), 21);
        // Side view: the arrow's altitude rise is along T.x (up), positive.
        for (a, b) in &side.arrows {
            assert!(b.1 > a.1);
        }
        // The longest arrow is ARROW_FRACTION of the larger extent (4 UL).
        let longest = side
            .arrows
            .iter()
            .map(|(a, b)| ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt())
            .fold(0.0, f64::max);
        assert!(longest <= ARROW_FRACTION * 4.0 + 1e-12 && longest > 0.1);
    }
}
