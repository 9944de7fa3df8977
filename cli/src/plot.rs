//! PNG figures people can read: time series (paper Figures 2-3) beside the PSD with the band
//! steps on log-log axes (Figure 4), one row per body axis.

use std::path::Path;
use std::sync::Once;

use anyhow::{Result, anyhow};
use eots_core::profile::BandPower;
use eots_core::psd::Psd;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// DejaVu Sans (Bitstream Vera license, see assets/), embedded so that plotting needs no
/// system fonts.
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is a valid TTF; if it were not, text would be missing, not wrong.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// A signal to draw in a time-series panel.
pub struct Trace<'a> {
    pub label: &'a str,
    pub samples: &'a [f64],
    pub sample_rate_hz: f64,
    pub color: RGBColor,
}

/// A PSD curve to draw in a spectrum panel.
pub struct Spectrum<'a> {
    pub label: &'a str,
    pub psd: &'a Psd,
    pub color: RGBColor,
}

/// One body axis: its row of the figure.
pub struct AxisRow<'a> {
    pub axis: &'a str,
    pub traces: Vec<Trace<'a>>,
    pub spectra: Vec<Spectrum<'a>>,
    /// The profile's band steps (averaged power per band).
    pub bands: &'a [BandPower],
}

pub const RAW: RGBColor = RGBColor(31, 119, 180);
pub const STANDARDIZED: RGBColor = RGBColor(255, 127, 14);
pub const STEPS: RGBColor = RGBColor(214, 39, 40);
pub const GREY: RGBColor = RGBColor(140, 140, 140);

fn draw_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> anyhow::Error + '_ {
    move |e| anyhow!("{}: cannot draw plot: {e}", path.display())
}

/// Draw the figure to `path` (PNG).
pub fn draw_figure(path: &Path, title: &str, rows: &[AxisRow]) -> Result<()> {
    register_font();
    let err = draw_err(path);
    // One time-series panel per trace (side by side, same scale, as the paper's Figures 2
    // and 3), then the spectrum.
    let traces = rows
        .iter()
        .map(|r| r.traces.len())
        .max()
        .unwrap_or(1)
        .max(1);
    let cols = traces + 1;
    let height = 360 * rows.len() as u32 + 60;
    let root = BitMapBackend::new(path, (800 * cols as u32, height)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let root = root.titled(title, (FAMILY, 26)).map_err(&err)?;
    let cells = root.split_evenly((rows.len(), cols));
    for (row, panels) in rows.iter().zip(cells.chunks(cols)) {
        let peak = row
            .traces
            .iter()
            .flat_map(|t| t.samples.iter())
            .fold(0.0f64, |a, v| a.max(v.abs()))
            .max(1e-9);
        for (trace, area) in row.traces.iter().zip(panels) {
            let caption = format!("{} angular rate: {}", row.axis, trace.label);
            draw_time(area, &caption, "rate [rad/s]", trace, peak).map_err(&err)?;
        }
        draw_spectrum(&panels[cols - 1], row).map_err(&err)?;
    }
    root.present().map_err(&err)?;
    Ok(())
}

/// Min/max envelope in at most `columns` columns, so a long record draws as its outline.
fn envelope(samples: &[f64], rate_hz: f64, columns: usize) -> Vec<(f64, f64)> {
    let per = samples.len().div_ceil(columns.max(1)).max(1);
    let mut out = Vec::with_capacity(2 * columns);
    for (c, chunk) in samples.chunks(per).enumerate() {
        let t = (c * per) as f64 / rate_hz;
        let (lo, hi) = chunk
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        out.push((t, lo));
        out.push((t, hi));
    }
    out
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// One signal against time, y from −peak to +peak.
fn draw_time(
    area: &Area,
    caption: &str,
    y_desc: &str,
    trace: &Trace,
    peak: f64,
) -> Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>> {
    let duration = (trace.samples.len() as f64 / trace.sample_rate_hz).max(1e-3);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FAMILY, 18))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..duration, -peak * 1.05..peak * 1.05)?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc(y_desc)
        .label_style((FAMILY, 13))
        .draw()?;
    chart.draw_series(LineSeries::new(
        envelope(trace.samples, trace.sample_rate_hz, 1500),
        trace.color,
    ))?;
    Ok(())
}

fn draw_spectrum(
    area: &Area,
    row: &AxisRow,
) -> Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>> {
    let fmax = row.bands.last().map_or(100.0, |b| b.selected_hz);
    let fmin = row
        .bands
        .iter()
        .find(|b| b.lower_hz > 0.0)
        .map_or(fmax / 1000.0, |b| b.lower_hz / 2.0);
    let mut values: Vec<f64> = row.bands.iter().map(|b| b.averaged_power).collect();
    for s in &row.spectra {
        values.extend(
            s.psd
                .density
                .iter()
                .enumerate()
                .filter(|(k, _)| (fmin..=fmax).contains(&s.psd.frequency_hz(*k)))
                .map(|(_, v)| *v),
        );
    }
    let top = values.iter().cloned().fold(0.0f64, f64::max).max(1e-30) * 3.0;
    let floor_wanted = values
        .iter()
        .cloned()
        .filter(|v| *v > 0.0)
        .fold(f64::INFINITY, f64::min);
    let bottom = floor_wanted.max(top * 1e-9).min(top / 10.0) / 3.0;
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{} PSD and band steps", row.axis), (FAMILY, 18))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(72)
        .build_cartesian_2d((fmin..fmax).log_scale(), (bottom..top).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("frequency [Hz]")
        .y_desc("PSD [(rad/s)²/Hz]")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style((FAMILY, 13))
        .draw()?;
    for s in &row.spectra {
        let color = s.color;
        let points: Vec<(f64, f64)> = (1..s.psd.density.len())
            .map(|k| (s.psd.frequency_hz(k), s.psd.density[k].max(bottom)))
            .filter(|(f, _)| *f >= fmin && *f <= fmax)
            .collect();
        chart
            .draw_series(LineSeries::new(points, color.mix(0.7)))?
            .label(s.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
    }
    let mut steps = Vec::with_capacity(2 * row.bands.len());
    for b in row.bands {
        let p = b.averaged_power.max(bottom);
        steps.push((b.lower_hz.max(fmin), p));
        steps.push((b.selected_hz, p));
    }
    chart
        .draw_series(LineSeries::new(steps, STEPS.stroke_width(3)))?
        .label("standardized (band averaged power)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], STEPS.stroke_width(3)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .label_font((FAMILY, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// A curve of a Bode plot: magnitude and phase over frequency.
pub struct BodeCurve<'a> {
    pub label: &'a str,
    pub f_hz: &'a [f64],
    pub magnitude_db: &'a [f64],
    pub phase_deg: &'a [f64],
    pub color: RGBColor,
}

pub const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
];

/// Bode magnitude and phase of several curves, one column per group (e.g. per axis).
pub fn draw_bode(path: &Path, title: &str, groups: &[(&str, Vec<BodeCurve>)]) -> Result<()> {
    register_font();
    let err = draw_err(path);
    let root =
        BitMapBackend::new(path, (800 * groups.len().max(1) as u32, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let root = root.titled(title, (FAMILY, 24)).map_err(&err)?;
    let cols = root.split_evenly((1, groups.len().max(1)));
    for ((name, curves), col) in groups.iter().zip(&cols) {
        let (top, bottom) = col.split_vertically(col.dim_in_pixel().1 * 3 / 5);
        let fmin = curves
            .iter()
            .flat_map(|c| c.f_hz.first())
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let fmax = curves
            .iter()
            .flat_map(|c| c.f_hz.last())
            .cloned()
            .fold(0.0, f64::max);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for c in curves {
            for &m in c.magnitude_db.iter().filter(|m| m.is_finite()) {
                lo = lo.min(m);
                hi = hi.max(m);
            }
        }
        let mut chart = ChartBuilder::on(&top)
            .caption(format!("{name}: |θ_LOS / T_d|"), (FAMILY, 18))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(64)
            .build_cartesian_2d((fmin..fmax).log_scale(), (lo - 5.0)..(hi + 5.0))
            .map_err(&err)?;
        chart
            .configure_mesh()
            .y_desc("magnitude [dB rad/(N·m)]")
            .label_style((FAMILY, 13))
            .draw()
            .map_err(&err)?;
        for c in curves {
            let color = c.color;
            chart
                .draw_series(LineSeries::new(
                    c.f_hz.iter().cloned().zip(c.magnitude_db.iter().cloned()),
                    color.stroke_width(2),
                ))
                .map_err(&err)?
                .label(c.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .label_font((FAMILY, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(&err)?;
        let mut chart = ChartBuilder::on(&bottom)
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d((fmin..fmax).log_scale(), -270.0..90.0)
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc("frequency [Hz]")
            .y_desc("phase [deg]")
            .label_style((FAMILY, 13))
            .draw()
            .map_err(&err)?;
        for c in curves {
            chart
                .draw_series(LineSeries::new(
                    c.f_hz.iter().cloned().zip(c.phase_deg.iter().cloned()),
                    c.color.stroke_width(2),
                ))
                .map_err(&err)?;
        }
    }
    root.present().map_err(&err)?;
    Ok(())
}

/// LOS angle against time, one row per axis (the paper's Figure 9).
pub fn draw_los(path: &Path, title: &str, rows: &[(&str, &[f64], f64)]) -> Result<()> {
    register_font();
    let err = draw_err(path);
    let root = BitMapBackend::new(path, (1600, 360 * rows.len() as u32 + 60)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let root = root.titled(title, (FAMILY, 24)).map_err(&err)?;
    let cells = root.split_evenly((rows.len().max(1), 1));
    for ((name, los_urad, rate_hz), area) in rows.iter().zip(&cells) {
        let trace = Trace {
            label: "LOS",
            samples: los_urad,
            sample_rate_hz: *rate_hz,
            color: RAW,
        };
        let peak = los_urad
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()))
            .max(1e-9);
        draw_time(
            area,
            &format!("{name} LOS angle"),
            "θ_LOS [µrad]",
            &trace,
            peak,
        )
        .map_err(&err)?;
    }
    root.present().map_err(&err)?;
    Ok(())
}

/// The LOS error budget, one row per axis: each source's share of the figure's square (left)
/// and the figure in each band of the disturbance profile (right, log frequency).
pub fn draw_budget(path: &Path, title: &str, axes: &[eots_core::budget::AxisBudget]) -> Result<()> {
    register_font();
    let err = draw_err(path);
    let root =
        BitMapBackend::new(path, (1600, 420 * axes.len().max(1) as u32 + 60)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let root = root.titled(title, (FAMILY, 24)).map_err(&err)?;
    for (b, row) in axes.iter().zip(root.split_evenly((axes.len().max(1), 1))) {
        let (left, right) = row.split_horizontally(560);
        let n = b.sources.len();
        let top = b
            .sources
            .iter()
            .map(|s| 100.0 * s.share)
            .fold(1.0f64, f64::max);
        let low = b
            .sources
            .iter()
            .map(|s| 100.0 * s.share)
            .fold(0.0f64, f64::min);
        let mut chart = ChartBuilder::on(&left)
            .caption(
                format!(
                    "{}: sources (total {:.2} µrad, squares add up to {:.0} %)",
                    b.axis.name(),
                    b.total_urad,
                    100.0 * b.closure()
                ),
                (FAMILY, 16),
            )
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(130)
            .build_cartesian_2d(
                low.min(0.0)..top * 1.1,
                (0..n.saturating_sub(1)).into_segmented(),
            )
            .map_err(&err)?;
        let names: Vec<&str> = b.sources.iter().map(|s| s.name).collect();
        chart
            .configure_mesh()
            .x_desc("share of the figure's square [%]")
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => names.get(*i).copied().unwrap_or("").to_string(),
                _ => String::new(),
            })
            .label_style((FAMILY, 13))
            .draw()
            .map_err(&err)?;
        chart
            .draw_series(b.sources.iter().enumerate().map(|(i, s)| {
                let color = if s.name == b.dominant_source {
                    STEPS
                } else {
                    RAW
                };
                Rectangle::new(
                    [
                        (0.0, SegmentValue::Exact(i)),
                        (100.0 * s.share, SegmentValue::Exact(i + 1)),
                    ],
                    color.filled(),
                )
            }))
            .map_err(&err)?;
        let f_lo = b
            .bands
            .iter()
            .map(|x| x.high_hz)
            .fold(f64::INFINITY, f64::min)
            .min(1.0)
            * 0.5;
        let f_hi = b.bands.iter().map(|x| x.high_hz).fold(1.0, f64::max);
        let peak = b.bands.iter().map(|x| x.urad).fold(1e-6, f64::max);
        let mut chart = ChartBuilder::on(&right)
            .caption(
                format!(
                    "{}: the figure per band (dominant {:.1}-{:.1} Hz)",
                    b.axis.name(),
                    b.dominant_band[0],
                    b.dominant_band[1]
                ),
                (FAMILY, 16),
            )
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d((f_lo..f_hi).log_scale(), 0.0..peak * 1.1)
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc("frequency [Hz]")
            .y_desc("LOS [µrad]")
            .label_style((FAMILY, 13))
            .draw()
            .map_err(&err)?;
        chart
            .draw_series(b.bands.iter().map(|x| {
                let dominant = [x.low_hz, x.high_hz] == b.dominant_band;
                Rectangle::new(
                    [(x.low_hz.max(f_lo), 0.0), (x.high_hz, x.urad)],
                    if dominant { STEPS } else { RAW }.filled(),
                )
            }))
            .map_err(&err)?;
    }
    root.present().map_err(&err)?;
    Ok(())
}
