//! The time-against-error plot (SVG): one point per run, coloured by optimization level,
//! the Pareto front joined by a line.

use plotters::prelude::*;

/// One point of the plot.
pub struct PlotPoint {
    /// Wall-clock seconds.
    pub seconds: f64,
    /// RMSE against the reference.
    pub error: f64,
    /// Optimization level (0–3), for the colour.
    pub level: u8,
    /// On the Pareto front.
    pub on_front: bool,
}

const LEVEL_COLOURS: [RGBColor; 4] = [
    RGBColor(0x44, 0x44, 0x44),
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
];

/// The plot as SVG text, log–log, with a title. Drawn in memory: the caller writes it as
/// the other outputs are written (atomically, never through a link or into a FIFO).
pub fn time_error_svg(title: &str, points: &[PlotPoint]) -> Result<String, String> {
    let finite: Vec<&PlotPoint> = points
        .iter()
        .filter(|p| p.seconds > 0.0 && p.error > 0.0 && p.error.is_finite())
        .collect();
    let (mut t0, mut t1, mut e0, mut e1) =
        (f64::MAX, f64::MIN_POSITIVE, f64::MAX, f64::MIN_POSITIVE);
    for p in &finite {
        t0 = t0.min(p.seconds);
        t1 = t1.max(p.seconds);
        e0 = e0.min(p.error);
        e1 = e1.max(p.error);
    }
    if finite.is_empty() {
        (t0, t1, e0, e1) = (1e-3, 1.0, 1e-3, 1.0);
    }
    let mut svg = String::new();
    let err = |e: &dyn std::fmt::Display| format!("the time-against-error plot: {e}");
    {
        let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (t0 / 1.5..t1 * 1.5).log_scale(),
                (e0 / 1.5..e1 * 1.5).log_scale(),
            )
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("seconds (wall clock)")
            .y_desc("RMSE against the reference")
            .draw()
            .map_err(|e| err(&e))?;
        let mut front: Vec<(f64, f64)> = finite
            .iter()
            .filter(|p| p.on_front)
            .map(|p| (p.seconds, p.error))
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(front, BLACK.stroke_width(1)))
            .map_err(|e| err(&e))?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK));
        for level in 0..4u8 {
            let colour = LEVEL_COLOURS[level as usize];
            let pts: Vec<&&PlotPoint> = finite.iter().filter(|p| p.level == level).collect();
            if pts.is_empty() {
                continue;
            }
            chart
                .draw_series(pts.iter().map(|p| {
                    let size = if p.on_front { 6 } else { 4 };
                    Circle::new((p.seconds, p.error), size, colour.filled())
                }))
                .map_err(|e| err(&e))?
                .label(format!("-O{level}"))
                .legend(move |(x, y)| Circle::new((x + 8, y), 4, colour.filled()));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_an_svg_with_every_point() {
        let points = [
            PlotPoint {
                seconds: 0.1,
                error: 0.2,
                level: 0,
                on_front: true,
            },
            PlotPoint {
                seconds: 0.05,
                error: 0.3,
                level: 2,
                on_front: true,
            },
            PlotPoint {
                seconds: 0.2,
                error: 0.25,
                level: 1,
                on_front: false,
            },
        ];
        let svg = time_error_svg("test", &points).unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.trim_end().ends_with("</svg>"));
        assert_eq!(
            svg.matches("<circle").count(),
            3 + 3,
            "three points and three legend marks"
        );
    }
}
