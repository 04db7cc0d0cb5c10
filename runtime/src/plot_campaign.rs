//! Campaign plots (SVG): propellant and miss histograms, the touchdown scatter with its 99 %
//! (and 3σ) ellipse, and a trajectory fan (many runs' side views over the reference).
//!
//! Data only, like `plot.rs`: records and the summary in, files out. Histogram bins are a pure
//! function of the values (⌈√n⌉ bins clamped to 10..=50 over [min, max]), so the same records
//! give the same picture.

use crate::campaign::stats::Ellipse;
use crate::campaign::{Record, Summary};
use crate::plot::{draw_err, range, PlotError, BOUND, CONE, SERIES};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// File names [`plot_campaign`] writes.
pub const FUEL_SVG: &str = "fuel.svg";
pub const MISS_SVG: &str = "miss.svg";
pub const TOUCHDOWN_SVG: &str = "touchdown.svg";
pub const FAN_SVG: &str = "fan.svg";

const TARGET: RGBColor = RGBColor(44, 160, 44);

/// Counts of `values` (finite ones) in equal bins over their range: (lower edge, width,
/// count) per bin. `None` when no value is finite.
pub fn histogram(values: &[f64]) -> Option<Vec<(f64, f64, u64)>> {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if v.is_empty() {
        return None;
    }
    let bins = ((v.len() as f64).sqrt().ceil() as usize).clamp(10, 50);
    let (lo, width) = if hi > lo {
        (lo, (hi - lo) / bins as f64)
    } else {
        let w = 0.1 * lo.abs().max(1.0);
        (lo - 0.5 * w * bins as f64, w)
    };
    let mut counts = vec![0u64; bins];
    for x in v {
        let i = (((x - lo) / width).floor() as usize).min(bins - 1);
        counts[i] += 1;
    }
    Some(
        counts
            .into_iter()
            .enumerate()
            .map(|(i, c)| (lo + i as f64 * width, width, c))
            .collect(),
    )
}

/// One histogram with labelled vertical marker lines (p50, p99, a capacity, …).
pub fn plot_histogram(
    path: &Path,
    title: &str,
    x_desc: &str,
    values: &[f64],
    markers: &[(String, f64)],
) -> Result<(), PlotError> {
    let bins = histogram(values)
        .ok_or_else(|| PlotError::Data(format!("{title}: no finite value to plot")))?;
    let top = bins.iter().map(|b| b.2).max().unwrap_or(1).max(1) as f64;
    let xr = range(
        bins.iter()
            .flat_map(|b| [b.0, b.0 + b.1])
            .chain(markers.iter().map(|m| m.1)),
    );
    let x_mid = 0.5 * (xr.start + xr.end);
    let root = SVGBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(xr, 0.0..1.1 * top)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("runs")
        .draw()
        .map_err(draw_err)?;
    chart
        .draw_series(bins.iter().map(|&(x, w, c)| {
            Rectangle::new([(x, 0.0), (x + w, c as f64)], SERIES.mix(0.6).filled())
        }))
        .map_err(draw_err)?;
    // Labels beside their lines, on the side towards the middle so none leaves the plot;
    // alternate heights keep neighbours apart.
    for (i, (label, x)) in markers.iter().filter(|m| m.1.is_finite()).enumerate() {
        let h = if *x > x_mid { HPos::Right } else { HPos::Left };
        let font = ("sans-serif", 14)
            .into_font()
            .color(&BOUND)
            .pos(Pos::new(h, VPos::Center));
        chart
            .draw_series(DashedLineSeries::new(
                vec![(*x, 0.0), (*x, 1.1 * top)],
                8,
                5,
                BOUND.stroke_width(2),
            ))
            .map_err(draw_err)?;
        let y = if i % 2 == 0 { 1.05 } else { 0.98 } * top;
        chart
            .draw_series(std::iter::once(Text::new(label.clone(), (*x, y), font)))
            .map_err(draw_err)?;
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

/// Points of an ellipse's outline (closed: the first point repeats at the end).
pub fn ellipse_outline(e: &Ellipse, points: usize) -> Vec<(f64, f64)> {
    let (s, c) = e.orientation_rad.sin_cos();
    (0..=points)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / points as f64;
            let (u, v) = (e.semi_major * t.cos(), e.semi_minor * t.sin());
            (e.center[0] + c * u - s * v, e.center[1] + s * u + c * v)
        })
        .collect()
}

/// Touchdown points (horizontal miss, per axis) with labelled ellipses and the target at the
/// origin, equal scales on both axes.
pub fn plot_touchdown(
    path: &Path,
    title: &str,
    points: &[[f64; 2]],
    ellipses: &[(String, Ellipse)],
) -> Result<(), PlotError> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .map(|p| (p[0], p[1]))
        .collect();
    if pts.is_empty() {
        return Err(PlotError::Data(format!(
            "{title}: no touchdown point to plot"
        )));
    }
    let outlines: Vec<(String, Vec<(f64, f64)>)> = ellipses
        .iter()
        .map(|(l, e)| (l.clone(), ellipse_outline(e, 180)))
        .collect();
    let all = || {
        pts.iter()
            .copied()
            .chain(outlines.iter().flat_map(|o| o.1.iter().copied()))
            .chain(std::iter::once((0.0, 0.0)))
    };
    let (xr, yr) = (range(all().map(|p| p.0)), range(all().map(|p| p.1)));
    // Equal scales: widen the shorter range to the longer one's span.
    let span = (xr.end - xr.start).max(yr.end - yr.start);
    let square = |r: std::ops::Range<f64>| {
        let mid = 0.5 * (r.start + r.end);
        (mid - 0.5 * span)..(mid + 0.5 * span)
    };
    let root = SVGBackend::new(path, (800, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(square(xr), square(yr))
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("downrange miss [m]")
        .y_desc("crossrange miss [m]")
        .draw()
        .map_err(draw_err)?;
    chart
        .draw_series(
            pts.iter()
                .map(|&p| Circle::new(p, 2, SERIES.mix(0.5).filled())),
        )
        .map_err(draw_err)?;
    for (i, (label, outline)) in outlines.into_iter().enumerate() {
        let color = if i == 0 { BOUND } else { CONE };
        chart
            .draw_series(LineSeries::new(outline, color.stroke_width(2)))
            .map_err(draw_err)?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .draw_series(std::iter::once(Cross::new(
            (0.0, 0.0),
            6,
            TARGET.stroke_width(2),
        )))
        .map_err(draw_err)?
        .label("target")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, TARGET));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()
        .map_err(draw_err)?;
    root.present().map_err(draw_err)?;
    Ok(())
}

/// A trajectory fan: every run's side view (downrange, altitude), m, thin and translucent,
/// over the reference (thick), if any.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrajectoryFan {
    pub title: String,
    pub runs: Vec<Vec<(f64, f64)>>,
    pub reference: Option<Vec<(f64, f64)>>,
}

pub fn plot_fan(path: &Path, fan: &TrajectoryFan) -> Result<(), PlotError> {
    let finite = |l: &[(f64, f64)]| -> Vec<(f64, f64)> {
        l.iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect()
    };
    let runs: Vec<Vec<(f64, f64)>> = fan
        .runs
        .iter()
        .map(|l| finite(l))
        .filter(|l| !l.is_empty())
        .collect();
    let reference = fan
        .reference
        .as_deref()
        .map(finite)
        .filter(|l| !l.is_empty());
    if runs.is_empty() && reference.is_none() {
        return Err(PlotError::Data(format!(
            "{}: no trajectory to plot",
            fan.title
        )));
    }
    let all = || runs.iter().flatten().chain(reference.iter().flatten());
    let (xr, yr) = (range(all().map(|p| p.0)), range(all().map(|p| p.1)));
    let root = SVGBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{} ({} runs)", fan.title, runs.len()),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(xr, yr)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("downrange [m]")
        .y_desc("altitude [m]")
        .draw()
        .map_err(draw_err)?;
    for l in runs {
        chart
            .draw_series(LineSeries::new(l, SERIES.mix(0.25).stroke_width(1)))
            .map_err(draw_err)?;
    }
    if let Some(r) = reference {
        chart
            .draw_series(LineSeries::new(r, BOUND.stroke_width(3)))
            .map_err(draw_err)?
            .label("reference")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BOUND));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(draw_err)?;
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

/// The summary plots into `dir` ([`FUEL_SVG`], [`MISS_SVG`], [`TOUCHDOWN_SVG`], and
/// [`FAN_SVG`]: the side views the records keep, in record order, over `fan_reference`, the
/// manifest's); a plot whose quantity no record has is skipped. Returns the files written.
/// Records in run order and the same manifest give the same bytes (a merge of shards draws
/// what the unsharded campaign drew).
pub fn plot_campaign(
    dir: &Path,
    summary: &Summary,
    records: &[Record],
    fan_reference: Option<&[[f64; 2]]>,
) -> Result<Vec<std::path::PathBuf>, PlotError> {
    let mut written = Vec::new();
    let title = |what: &str| format!("{} — {what} ({} runs)", summary.campaign, summary.n);
    if let Some(f) = &summary.fuel {
        let fuel: Vec<f64> = records.iter().filter_map(|r| r.fuel).collect();
        let mut markers = vec![
            (format!("p50 {:.1} kg", f.used.p50), f.used.p50),
            (format!("p99 {:.1} kg", f.used.p99), f.used.p99),
        ];
        if let Some(c) = f.capacity {
            markers.push((format!("capacity {c:.1} kg"), c));
        }
        let p = dir.join(FUEL_SVG);
        plot_histogram(
            &p,
            &title("propellant"),
            "propellant used [kg]",
            &fuel,
            &markers,
        )?;
        written.push(p);
    }
    if let Some(m) = &summary.miss {
        let radial: Vec<f64> = records
            .iter()
            .filter_map(|r| r.miss.map(|m| m.radial))
            .collect();
        let markers = vec![
            (format!("CEP50 {:.2} m", m.cep50), m.cep50),
            (format!("p99 {:.2} m", m.radial.p99), m.radial.p99),
        ];
        let p = dir.join(MISS_SVG);
        plot_histogram(
            &p,
            &title("radial miss"),
            "radial miss [m]",
            &radial,
            &markers,
        )?;
        written.push(p);
        let points: Vec<[f64; 2]> = records
            .iter()
            .filter_map(|r| r.miss.map(|m| m.axes))
            .collect();
        let mut ellipses = Vec::new();
        if let Some(e) = &m.ellipse_99 {
            ellipses.push(("99 % ellipse".to_string(), e.clone()));
        }
        if let Some(e) = &m.ellipse_3sigma {
            ellipses.push(("3σ ellipse".to_string(), e.clone()));
        }
        let p = dir.join(TOUCHDOWN_SVG);
        plot_touchdown(&p, &title("touchdown"), &points, &ellipses)?;
        written.push(p);
    }
    let pairs = |l: &[[f64; 2]]| l.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>();
    let fan = TrajectoryFan {
        title: format!("{} — flown side views", summary.campaign),
        runs: records
            .iter()
            .filter_map(|r| r.side_view.as_deref().map(pairs))
            .collect(),
        reference: fan_reference.map(pairs),
    };
    if !fan.runs.is_empty() {
        let p = dir.join(FAN_SVG);
        plot_fan(&p, &fan)?;
        written.push(p);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::stats::Ellipse;

    #[test]
    fn histogram_bins_of_known_values() {
        // 100 values 0..99 → 10 bins of width 9.9: 10 per bin (99 lands in the last).
        let v: Vec<f64> = (0..100).map(f64::from).collect();
        let h = histogram(&v).unwrap();
        assert_eq!(h.len(), 10);
        assert!(h.iter().all(|b| b.2 == 10), "{h:?}");
        assert!((h[0].1 - 9.9).abs() < 1e-12);
        // 2500 values → 50 bins; counts add up; NaN is not counted.
        let mut v: Vec<f64> = (0..2500).map(|i| (i as f64 * 0.37).sin()).collect();
        v.push(f64::NAN);
        let h = histogram(&v).unwrap();
        assert_eq!(h.len(), 50);
        assert_eq!(h.iter().map(|b| b.2).sum::<u64>(), 2500);
        // All equal: one value, a bin around it.
        let h = histogram(&[5.0, 5.0]).unwrap();
        assert_eq!(h.iter().map(|b| b.2).sum::<u64>(), 2);
        assert!(h.iter().any(|b| b.0 <= 5.0 && 5.0 < b.0 + b.1 && b.2 == 2));
        assert!(histogram(&[f64::NAN]).is_none());
    }

    #[test]
    fn ellipse_outline_lies_on_the_ellipse() {
        let e = Ellipse::of_covariance([3.0, -1.0], [[5.0, 2.0], [2.0, 2.0]], 3.0349);
        for (x, y) in ellipse_outline(&e, 64) {
            let (s, c) = e.orientation_rad.sin_cos();
            let (dx, dy) = (x - 3.0, y + 1.0);
            let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
            let r = (u / e.semi_major).powi(2) + (v / e.semi_minor).powi(2);
            assert!((r - 1.0).abs() < 1e-12);
        }
    }
}
