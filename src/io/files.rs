//! Files, written atomically (temporary file, then rename), and the SVG line plots every
//! report draws.

use crate::error::{Error, Result};
use crate::math::Real;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Writes `bytes` to `path` through a temporary sibling and a rename, so a reader never sees
/// half a file and an interrupted write leaves the old file intact.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        use std::io::Write;
        f.write_all(bytes)?;
        f.sync_all()
    });
    // A failed write (disk full, ...) leaves neither a torn file nor its temporary behind.
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(&tmp, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// Writes `value` to `path` as pretty-printed JSON, atomically ([`write_atomic`]).
pub fn write_json_atomic(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::io(path, std::io::Error::other(e.to_string())))?;
    write_atomic(path, text.as_bytes())
}

/// A plotting error at `path` as an I/O error of that file.
pub fn svg_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::io(path, std::io::Error::other(e.to_string()))
}

/// The SVG of `size` pixels that `draw` makes on a white page, written to `path`.
pub fn write_svg(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
) -> Result<()> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| svg_err(path, e))?;
        draw(&root)?;
        root.present().map_err(|e| svg_err(path, e))?;
    }
    write_atomic(path, buf.as_bytes())
}

/// The series labels of `chart` (drawing into `path`) in a white box with a black border.
pub fn draw_legend<'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, CT>,
    path: &Path,
) -> Result<()> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| svg_err(path, e))
}

/// A lab band to draw on the curve plot: (strength range [MPa], displacement range [mm]).
pub type Band = ([Real; 2], [Real; 2]);

/// Stress-displacement curves as SVG: `(label, points (mm, MPa))`, with an optional lab band.
pub fn curves_svg(
    path: &Path,
    title: &str,
    curves: &[(String, Vec<(Real, Real)>)],
    band: Option<Band>,
) -> Result<()> {
    let desc = (
        "platen displacement (mm)",
        "nominal stress 2P/(pi D t) (MPa)",
    );
    line_chart(path, title, desc, curves, band, true)
}

/// A generic x-y line plot; axes from zero when `from_zero`, else fitted to the data.
pub fn xy_svg(
    path: &Path,
    title: &str,
    (x_desc, y_desc): (&str, &str),
    series: &[(String, Vec<(Real, Real)>)],
    from_zero: bool,
) -> Result<()> {
    line_chart(path, title, (x_desc, y_desc), series, None, from_zero)
}

/// Line series with a legend; `band` (strength, displacement ranges) drawn as a box; axes from
/// zero when `from_zero`, else fitted to the data.
fn line_chart(
    path: &Path,
    title: &str,
    desc: (&str, &str),
    series: &[(String, Vec<(Real, Real)>)],
    band: Option<Band>,
    from_zero: bool,
) -> Result<()> {
    write_svg(path, (800, 560), |root| {
        let pts = series.iter().flat_map(|s| s.1.iter());
        let inf = Real::INFINITY;
        let (mut x0, mut x1, mut y0, mut y1) = pts
            .fold((inf, -inf, inf, -inf), |(a, b, c, d), p| {
                (a.min(p.0), b.max(p.0), c.min(p.1), d.max(p.1))
            });
        if let Some((s, d)) = band {
            x1 = x1.max(1.1 * d[1]);
            y1 = y1.max(1.1 * s[1]);
        }
        if from_zero {
            (x0, y0) = (0.0, 0.0);
        }
        if !(x0.is_finite() && x1 > x0) {
            (x0, x1) = (0.0, 1.0);
        }
        if !(y0.is_finite() && y1 > y0) {
            (y0, y1) = (0.0, 1.0);
        }
        let pad = 0.05 * (y1 - y0);
        let ylo = if from_zero { y0 } else { y0 - pad };
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, ylo..(y1 + pad))
            .map_err(|e| svg_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(desc.0)
            .y_desc(desc.1)
            .draw()
            .map_err(|e| svg_err(path, e))?;
        if let Some((s, d)) = band {
            let fill = RGBColor(255, 200, 120);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(d[0], s[0]), (d[1], s[1])],
                    fill.mix(0.5).filled(),
                )))
                .map_err(|e| svg_err(path, e))?
                .label("lab range (peak)")
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], fill.filled()));
        }
        for (k, (label, p)) in series.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(p.iter().cloned(), color.stroke_width(2)))
                .map_err(|e| svg_err(path, e))?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        draw_legend(&mut chart, path)
    })
}
