//! Sweep plots (SVG): one figure per swept parameter, a panel per reported quantity (the
//! mission's objective, time of flight, fuel, miss) against the parameter's cases.
//!
//! Data only, like `plot.rs`: the cases in, a file out. A case that solved `optimal` is a
//! filled dot on the line through its neighbours; any other status that still has a value (a
//! best iterate at the iteration limit, an `inaccurate` solution) is a hollow dot off the line,
//! so that a reader sees which points are answers. The nominal is a dashed horizontal line.

use crate::plot::{draw_err, range, PlotError, BOUND, SERIES};
use plotters::prelude::*;
use std::path::Path;

/// One case of a panel: the parameter's case `x`, the quantity `y`, and whether it is an
/// answer (`optimal`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepPoint {
    pub x: f64,
    pub y: f64,
    pub optimal: bool,
}

/// One quantity against the parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPanel {
    /// The axis title with its unit (`objective`, `tf [s]`).
    pub y_desc: String,
    /// The nominal's value, when it solved.
    pub nominal: Option<f64>,
    pub points: Vec<SweepPoint>,
}

/// A parameter's figure: panels stacked, sharing the x axis.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepFigure {
    pub title: String,
    /// The x axis title (`change from nominal [%]`, or the parameter with its unit).
    pub x_desc: String,
    pub panels: Vec<SweepPanel>,
}

/// Writes `figure` to `path`. A panel without a finite point is drawn empty with its title;
/// a figure without any finite point is an error.
pub fn plot_sweep(path: &Path, figure: &SweepFigure) -> Result<(), PlotError> {
    let finite = |p: &&SweepPoint| p.x.is_finite() && p.y.is_finite();
    if figure
        .panels
        .iter()
        .all(|p| p.points.iter().filter(finite).count() == 0)
    {
        return Err(PlotError::Data(format!(
            "{}: no case with a value to plot",
            figure.title
        )));
    }
    let xr = range(
        figure
            .panels
            .iter()
            .flat_map(|p| p.points.iter().filter(finite).map(|q| q.x)),
    );
    let rows = figure.panels.len().max(1);
    let root = SVGBackend::new(path, (900, 260 * rows as u32 + 60)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let root = root
        .titled(&figure.title, ("sans-serif", 20))
        .map_err(draw_err)?;
    for (panel, area) in figure.panels.iter().zip(root.split_evenly((rows, 1))) {
        let mut points: Vec<SweepPoint> = panel.points.iter().filter(finite).copied().collect();
        points.sort_by(|a, b| a.x.total_cmp(&b.x));
        let yr = range(points.iter().map(|p| p.y).chain(panel.nominal));
        let mut chart = ChartBuilder::on(&area)
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.clone(), yr)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc(figure.x_desc.as_str())
            .y_desc(panel.y_desc.as_str())
            .draw()
            .map_err(draw_err)?;
        if let Some(n) = panel.nominal.filter(|n| n.is_finite()) {
            chart
                .draw_series(DashedLineSeries::new(
                    [(xr.start, n), (xr.end, n)],
                    6,
                    4,
                    BOUND.stroke_width(1),
                ))
                .map_err(draw_err)?
                .label("nominal")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BOUND));
        }
        let answers: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| p.optimal)
            .map(|p| (p.x, p.y))
            .collect();
        chart
            .draw_series(LineSeries::new(
                answers.iter().copied(),
                SERIES.stroke_width(2),
            ))
            .map_err(draw_err)?;
        chart
            .draw_series(answers.iter().map(|&p| Circle::new(p, 4, SERIES.filled())))
            .map_err(draw_err)?
            .label("optimal")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, SERIES.filled()));
        let others: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| !p.optimal)
            .map(|p| (p.x, p.y))
            .collect();
        if !others.is_empty() {
            chart
                .draw_series(
                    others
                        .iter()
                        .map(|&p| Circle::new(p, 5, SERIES.stroke_width(2))),
                )
                .map_err(draw_err)?
                .label("not optimal (best iterate)")
                .legend(|(x, y)| Circle::new((x + 10, y), 5, SERIES.stroke_width(2)));
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn figure() -> SweepFigure {
        SweepFigure {
            title: "sweep T: r0".into(),
            x_desc: "change from nominal [%]".into(),
            panels: vec![
                SweepPanel {
                    y_desc: "objective".into(),
                    nominal: Some(44.2),
                    points: vec![
                        SweepPoint {
                            x: -10.0,
                            y: 49.6,
                            optimal: true,
                        },
                        SweepPoint {
                            x: 10.0,
                            y: 41.7,
                            optimal: true,
                        },
                        SweepPoint {
                            x: 20.0,
                            y: 40.1,
                            optimal: false,
                        },
                        SweepPoint {
                            x: 5.0,
                            y: f64::NAN,
                            optimal: false,
                        },
                    ],
                },
                SweepPanel {
                    y_desc: "tf [s]".into(),
                    nominal: Some(72.3),
                    points: vec![SweepPoint {
                        x: -10.0,
                        y: 65.3,
                        optimal: true,
                    }],
                },
            ],
        }
    }

    #[test]
    fn a_sweep_figure_is_written_with_both_kinds_of_points() {
        let dir = std::env::temp_dir().join(format!("descent-plot-sweep-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r0.svg");
        plot_sweep(&path, &figure()).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.starts_with("<svg"));
        for text in [
            "sweep T: r0",
            "objective",
            "tf [s]",
            "nominal",
            "not optimal",
        ] {
            assert!(svg.contains(text), "{text} in the figure");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_sweep_without_values_is_a_data_error_not_a_blank_figure() {
        let mut f = figure();
        for p in &mut f.panels {
            p.points.retain(|q| !q.y.is_finite());
        }
        let path = std::env::temp_dir().join("descent-plot-sweep-empty.svg");
        assert!(matches!(plot_sweep(&path, &f), Err(PlotError::Data(_))));
    }
}
