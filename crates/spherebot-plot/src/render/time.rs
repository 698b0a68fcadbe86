//! Drawing time-series figures (two panels over t, a legend right of each)
//! and the top view of 3D runs.

use super::{err, legend_frame, legend_text, no_data_note, plot_top, Draw, Mesh, Page, SIZE};
use crate::axes::{equal_scale, value_range, Axis};
use crate::figure::{Dash, Figure, Line, Marker, Panel, TopView};
use crate::font::text;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

const X_TICKS: usize = 11;
const Y_TICKS: usize = 7;
const LEGEND_WIDTH: u32 = 270;

impl Draw for Figure {
    const PAGE: Page = Page {
        size: SIZE,
        title_size: 30.0,
        margin: (10, 4, 0, 0),
    };

    fn stem(&self) -> &str {
        self.stem
    }

    fn title(&self) -> &str {
        &self.title
    }

    fn draw_body<DB: DrawingBackend>(&self, body: &DrawingArea<DB, Shift>) -> Result<(), String> {
        for (area, panel) in body.split_evenly((2, 1)).iter().zip(&self.panels) {
            draw_panel(area, panel, self.x_range, &self.markers)?;
        }
        Ok(())
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    x_range: (f64, f64),
    markers: &[Marker],
) -> Result<(), String> {
    let (width, _) = area.dim_in_pixel();
    let (plot_area, legend_area) = area.split_horizontally(width.saturating_sub(LEGEND_WIDTH));
    let y_range = value_range(panel.value_span());

    let mut chart = ChartBuilder::on(&plot_area)
        .caption(&panel.caption, text(21.0))
        .margin_left(8)
        .margin_right(16)
        .margin_top(4)
        .margin_bottom(4)
        .x_label_area_size(50)
        .y_label_area_size(86)
        .build_cartesian_2d(Axis::new(x_range), Axis::new(y_range))
        .map_err(err)?;
    Mesh {
        x_desc: "t (s)",
        y_desc: &panel.y_desc,
        x_range,
        y_range,
        ticks: (X_TICKS, Y_TICKS),
        y_counts: false,
        font_sizes: (17.0, 19.0),
        max_light_lines: Some(1),
        axis_line: true,
    }
    .draw(&mut chart)?;

    for l in &panel.lines {
        draw_line(&mut chart, l)?;
    }
    draw_markers(&mut chart, markers, x_range, y_range)?;
    if panel.lines.iter().all(|l| l.segments.is_empty()) {
        no_data_note(&chart)?;
    }

    // The legend, to the right of the plot, its top level with the plot's.
    let top = plot_top(&chart, &legend_area);
    draw_legend(&legend_area, &panel.lines, top)
}

/// Every segment of `l` on `chart`, in its colour, width and dash.
fn draw_line<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<Axis, Axis>>,
    l: &Line,
) -> Result<(), String> {
    let style = l.color.stroke_width(l.width);
    for seg in &l.segments {
        match l.dash {
            Dash::Solid => chart
                .draw_series(LineSeries::new(seg.iter().copied(), style))
                .map(|_| ()),
            Dash::Dashed => chart
                .draw_series(DashedLineSeries::new(seg.iter().copied(), 10, 6, style))
                .map(|_| ()),
            Dash::Dotted => chart
                .draw_series(DashedLineSeries::new(seg.iter().copied(), 3, 5, style))
                .map(|_| ()),
        }
        .map_err(err)?;
    }
    Ok(())
}

/// A dashed vertical line at each marker's time over the whole value axis,
/// its label beside it near the top (on the left of the line in the right
/// quarter of the axis, so that it stays inside the plot); labels of
/// several markers one below the other.
fn draw_markers<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<Axis, Axis>>,
    markers: &[Marker],
    x_range: (f64, f64),
    y_range: (f64, f64),
) -> Result<(), String> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    for (i, m) in markers.iter().enumerate() {
        let style = m.color.stroke_width(2);
        chart
            .draw_series(DashedLineSeries::new(
                [(m.t, y_range.0), (m.t, y_range.1)],
                4,
                4,
                style,
            ))
            .map_err(err)?;
        let right = m.t > x_range.0 + 0.75 * (x_range.1 - x_range.0);
        let (h, dx) = if right {
            (HPos::Right, -6)
        } else {
            (HPos::Left, 6)
        };
        let font = text(15.0).color(&m.color).pos(Pos::new(h, VPos::Top));
        let dy = 6 + 20 * i as i32;
        let label = EmptyElement::at((m.t, y_range.1)) + Text::new(m.label.clone(), (dx, dy), font);
        chart.plotting_area().draw(&label).map_err(err)?;
    }
    Ok(())
}

/// One entry per line (a sample of its stroke and its label), in the
/// largest font from 17 px down to 10 px at which every entry fits.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lines: &[Line],
    top: i32,
) -> Result<(), String> {
    if lines.is_empty() {
        return Ok(());
    }
    let (width, height) = area.dim_in_pixel();
    let sample = 40;
    let text_x = sample + 12;
    let room = (width as i32 - text_x - 8).max(10);
    let labels: Vec<String> = lines.iter().map(Line::legend).collect();
    let rows = lines.len() as i32;
    let available = (height as i32 - top - 8).max(rows);
    let mut size = 17.0_f64;
    loop {
        let row_h = (size * 1.45).round() as i32;
        let widest = labels
            .iter()
            .map(|t| {
                area.estimate_text_size(t, &text(size))
                    .map(|(w, _)| w as i32)
            })
            .try_fold(0, |m, w| w.map(|w| m.max(w)))
            .map_err(err)?;
        if size <= 10.0 || (widest <= room && row_h * rows + 12 <= available) {
            break;
        }
        size -= 1.0;
    }
    let row_h = (size * 1.45).round() as i32;
    legend_frame(area, top, row_h * rows + 12)?;
    for (i, (l, label)) in lines.iter().zip(&labels).enumerate() {
        let y = top + 6 + row_h * i as i32 + row_h / 2;
        let (x0, x1) = (10, 10 + sample - 8);
        let style = l.color.stroke_width(l.width);
        let stroke = vec![(x0, y), (x1, y)];
        match l.dash {
            Dash::Solid => area.draw(&PathElement::new(stroke, style)),
            Dash::Dashed => area.draw(&DashedPathElement::new(stroke, 10, 6, style)),
            Dash::Dotted => area.draw(&DashedPathElement::new(stroke, 3, 5, style)),
        }
        .map_err(err)?;
        legend_text(area, label, (text_x, y), size)?;
    }
    Ok(())
}

impl Draw for TopView {
    const PAGE: Page = Page {
        size: SIZE,
        title_size: 30.0,
        margin: (0, 0, 0, 0),
    };

    fn stem(&self) -> &str {
        self.stem
    }

    fn title(&self) -> &str {
        &self.title
    }

    /// The x–y paths with heading arrows, equal scales on both axes.
    fn draw_body<DB: DrawingBackend>(&self, body: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (x, y) = self.extent();
        // The plot's size inside the figure, for equal scales.
        let plot = (
            SIZE.0 as f64 - LEGEND_WIDTH as f64 - 120.0,
            SIZE.1 as f64 - 160.0,
        );
        let (xr, yr) = equal_scale(x, y, plot);
        let half_x = 0.5 * (xr.1 - xr.0);
        let (width, _) = body.dim_in_pixel();
        let (plot_area, legend_area) = body.split_horizontally(width.saturating_sub(LEGEND_WIDTH));
        let mut chart = ChartBuilder::on(&plot_area)
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(86)
            .build_cartesian_2d(Axis::new(xr), Axis::new(yr))
            .map_err(err)?;
        Mesh {
            x_desc: "x (m)",
            y_desc: "y (m)",
            x_range: xr,
            y_range: yr,
            ticks: (X_TICKS, Y_TICKS),
            y_counts: false,
            font_sizes: (17.0, 19.0),
            max_light_lines: Some(1),
            axis_line: false,
        }
        .draw(&mut chart)?;
        let arrow = 0.06 * half_x;
        for l in &self.references {
            draw_line(&mut chart, l)?;
        }
        let mut lines = Vec::new();
        for path in &self.paths {
            let pts = &path.points;
            let style = path.color.stroke_width(2);
            chart
                .draw_series(LineSeries::new(pts.iter().map(|p| (p.1, p.2)), style))
                .map_err(err)?;
            let mut next = f64::NEG_INFINITY;
            for &(t, x, y, psi) in pts {
                if t + 1e-9 < next {
                    continue;
                }
                next = t + self.arrow_every;
                let (dx, dy) = (arrow * psi.cos(), arrow * psi.sin());
                let tip = (x + dx, y + dy);
                let back = |a: f64| {
                    let (s, co) = (psi + a).sin_cos();
                    (tip.0 - 0.35 * arrow * co, tip.1 - 0.35 * arrow * s)
                };
                for seg in [[(x, y), tip], [tip, back(0.5)], [tip, back(-0.5)]] {
                    chart
                        .draw_series(LineSeries::new(seg, style))
                        .map_err(err)?;
                }
            }
            let drawn = vec![pts.iter().map(|p| (p.1, p.2)).collect()];
            lines.push(Line::new(
                path.label.clone(),
                path.color,
                Dash::Solid,
                2,
                drawn,
            ));
        }
        lines.extend(self.references.iter().cloned());
        let top = plot_top(&chart, &legend_area);
        draw_legend(&legend_area, &lines, top)
    }
}
