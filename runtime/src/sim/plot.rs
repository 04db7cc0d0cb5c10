//! The reference-vs-flown figure of a closed-loop run (SVG): the side view (downrange against
//! altitude, to scale), altitude, thrust magnitude and tracking error against time. The
//! reference is dashed, the flight solid.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

use super::result::SimResult;
use crate::plot::{draw_err, range, PlotError, BOUND, CONE, SERIES};
use crate::plot_successive::downrange_direction;
use crate::trajectory::Trajectory;

/// One curve of a panel.
struct Curve {
    label: &'static str,
    points: Vec<(f64, f64)>,
    color: RGBColor,
    dashed: bool,
}

fn column<'t>(tr: &'t Trajectory, name: &str) -> Result<&'t [f64], PlotError> {
    tr.column(name)
        .map(|c| c.values.as_slice())
        .ok_or_else(|| PlotError::Data(format!("the flown trajectory has no column `{name}`")))
}

fn vector(tr: &Trajectory, base: &str) -> Result<Vec<[f64; 3]>, PlotError> {
    let [x, y, z] = ["x", "y", "z"].map(|s| column(tr, &format!("{base}.{s}")));
    let (x, y, z) = (x?, y?, z?);
    Ok((0..tr.nodes()).map(|k| [x[k], y[k], z[k]]).collect())
}

fn finite(points: impl Iterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    points
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect()
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    x_desc: &str,
    y_desc: &str,
    curves: &[Curve],
    limits: &[(String, f64)],
    equal_scale: bool,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let mut xr = range(curves.iter().flat_map(|c| c.points.iter().map(|p| p.0)));
    let mut yr = range(
        curves
            .iter()
            .flat_map(|c| c.points.iter().map(|p| p.1))
            .chain(limits.iter().map(|l| l.1)),
    );
    if equal_scale {
        let (w, h) = area.dim_in_pixel();
        let (pw, ph) = (
            w.saturating_sub(95).max(1) as f64,
            h.saturating_sub(85).max(1) as f64,
        );
        let s = ((xr.end - xr.start) / pw).max((yr.end - yr.start) / ph);
        let widen = |r: std::ops::Range<f64>, px: f64| {
            let c = 0.5 * (r.start + r.end);
            (c - 0.5 * s * px)..(c + 0.5 * s * px)
        };
        (xr, yr) = (widen(xr, pw), widen(yr, ph));
    }
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(xr.clone(), yr)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .draw()
        .map_err(draw_err)?;
    for (label, v) in limits.iter().filter(|l| l.1.is_finite()) {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(xr.start, *v), (xr.end, *v)],
                4,
                4,
                BOUND.mix(0.6).stroke_width(1),
            ))
            .map_err(draw_err)?
            .label(label.clone())
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BOUND));
    }
    for c in curves {
        let color = c.color;
        if c.dashed {
            chart
                .draw_series(DashedLineSeries::new(
                    c.points.clone(),
                    8,
                    5,
                    color.stroke_width(2),
                ))
                .map_err(draw_err)?
                .label(c.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        } else {
            chart
                .draw_series(LineSeries::new(c.points.clone(), color.stroke_width(2)))
                .map_err(draw_err)?
                .label(c.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()
        .map_err(draw_err)?;
    Ok(())
}

/// Draws the figure of `result` to `path` (SVG). `thrust_limits` (label, N) are drawn as
/// dashed lines in the thrust panel.
pub fn plot_simulation(
    path: &Path,
    result: &SimResult,
    title: Option<&str>,
    thrust_limits: &[(String, f64)],
) -> Result<(), PlotError> {
    let tr = &result.trajectory;
    let up = result.columns.up.min(2);
    let flown = vector(tr, &result.columns.position)?;
    let reference = vector(tr, "r_ref")?;
    if !flown.iter().any(|p| p.iter().all(|c| c.is_finite())) {
        return Err(PlotError::Data("no finite flown point to plot".into()));
    }
    let e = downrange_direction(&reference, up);
    let side = |p: &[f64; 3]| (p[0] * e[0] + p[1] * e[1] + p[2] * e[2], p[up]);
    let t = &tr.t;
    let series = |name: &str| -> Result<Vec<(f64, f64)>, PlotError> {
        Ok(finite(
            t.iter().copied().zip(column(tr, name)?.iter().copied()),
        ))
    };
    let axis = ["x", "y", "z"][up];

    let root = SVGBackend::new(path, (1400, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let root = match title {
        Some(s) => root.titled(s, ("sans-serif", 22)).map_err(draw_err)?,
        None => root,
    };
    let cells = root.split_evenly((2, 2));
    panel(
        &cells[0],
        "Side view",
        "downrange [m]",
        &format!("altitude {axis} [m]"),
        &[
            Curve {
                label: "reference",
                points: finite(reference.iter().map(side)),
                color: CONE,
                dashed: true,
            },
            Curve {
                label: "flown",
                points: finite(flown.iter().map(side)),
                color: SERIES,
                dashed: false,
            },
        ],
        &[],
        true,
    )?;
    panel(
        &cells[1],
        "Altitude",
        "t [s]",
        &format!("{axis} [m]"),
        &[
            Curve {
                label: "reference",
                points: finite(t.iter().zip(&reference).map(|(&t, p)| (t, p[up]))),
                color: CONE,
                dashed: true,
            },
            Curve {
                label: "flown",
                points: finite(t.iter().zip(&flown).map(|(&t, p)| (t, p[up]))),
                color: SERIES,
                dashed: false,
            },
        ],
        &[],
        false,
    )?;
    panel(
        &cells[2],
        "Thrust magnitude",
        "t [s]",
        "‖T‖ [N]",
        &[
            Curve {
                label: "reference",
                points: series("thrust_ref")?,
                color: CONE,
                dashed: true,
            },
            Curve {
                label: "delivered",
                points: series("thrust")?,
                color: SERIES,
                dashed: false,
            },
        ],
        thrust_limits,
        false,
    )?;
    panel(
        &cells[3],
        "Tracking error",
        "t [s]",
        "‖r_ref − r‖ [m]",
        &[Curve {
            label: "position error",
            points: series("e_r")?,
            color: SERIES,
            dashed: false,
        }],
        &[],
        false,
    )?;
    root.present().map_err(draw_err)?;
    Ok(())
}
