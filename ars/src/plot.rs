//! Learning-curve charts as PNG, with an embedded font (no system fonts).
//!
//! A series is a name and one or more run folders (or `curve.csv` files);
//! each series is drawn as its median over runs, with the min-max band,
//! against training rollouts.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;

/// One named group of runs.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub name: String,
    /// Run folders or curve.csv files.
    pub runs: Vec<PathBuf>,
}

/// Parses `NAME=PATH[,PATH...]`.
pub fn parse_series(s: &str) -> Result<Series, String> {
    let (name, paths) = s.split_once('=').ok_or_else(|| format!("--series {s:?}: expected NAME=PATH[,PATH...]"))?;
    let runs: Vec<PathBuf> = paths.split(',').filter(|p| !p.is_empty()).map(PathBuf::from).collect();
    if runs.is_empty() {
        return Err(format!("--series {s:?}: no run given"));
    }
    Ok(Series { name: name.to_owned(), runs })
}

/// `(rollouts, value)` of `column` from a run's curve.csv.
pub fn read_curve(run: &Path, column: &str) -> Result<Vec<(f64, f64)>, String> {
    let path = if run.is_dir() { run.join("curve.csv") } else { run.to_path_buf() };
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or_else(|| format!("{}: empty", path.display()))?.split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column {name:?} (has {header:?})", path.display()))
    };
    let (x, y) = (col("rollouts")?, col(column)?);
    lines
        .filter(|l| !l.is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok());
            match (num(x), num(y)) {
                (Some(a), Some(b)) => Ok((a, b)),
                _ => Err(format!("{}: bad row {l:?}", path.display())),
            }
        })
        .collect()
}

/// Median, min and max per rollout count over the runs of a series.
pub fn summarize(curves: &[Vec<(f64, f64)>]) -> Vec<(f64, f64, f64, f64)> {
    let mut xs: Vec<f64> = curves.iter().flat_map(|c| c.iter().map(|p| p.0)).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    xs.into_iter()
        .map(|x| {
            let mut ys: Vec<f64> = curves.iter().filter_map(|c| c.iter().find(|p| p.0 == x).map(|p| p.1)).collect();
            ys.sort_by(f64::total_cmp);
            let n = ys.len();
            let median = if n % 2 == 1 { ys[n / 2] } else { (ys[n / 2 - 1] + ys[n / 2]) / 2.0 };
            (x, median, ys[0], ys[n - 1])
        })
        .collect()
}

static FONT: Once = Once::new();

/// Registers the embedded DejaVu Sans as plotters' "sans-serif".
pub fn register_font() {
    FONT.call_once(|| {
        // The bundled TTF always parses.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    });
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Draws the series' `column` against rollouts into `out` (PNG).
pub fn plot(series: &[Series], column: &str, title: &str, out: &Path) -> Result<(), String> {
    register_font();
    let mut data = Vec::new();
    for s in series {
        let curves = s.runs.iter().map(|r| read_curve(r, column)).collect::<Result<Vec<_>, _>>()?;
        data.push((s, summarize(&curves)));
    }
    let all = data.iter().flat_map(|(_, d)| d.iter());
    let (mut x1, mut y0, mut y1) = (1.0f64, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, _, lo, hi) in all {
        x1 = x1.max(x);
        y0 = y0.min(lo);
        y1 = y1.max(hi);
    }
    if !y0.is_finite() {
        return Err("no data to plot".into());
    }
    let pad = ((y1 - y0) * 0.05).max(1e-6);
    let e = |err: &dyn std::fmt::Display| format!("{}: {err}", out.display());
    let root = BitMapBackend::new(out, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x1, (y0 - pad)..(y1 + pad))
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc("training rollouts")
        .y_desc(column.replace('_', " "))
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|x| e(&x))?;
    for (i, (s, d)) in data.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        let band: Vec<(f64, f64)> = d.iter().map(|p| (p.0, p.3)).chain(d.iter().rev().map(|p| (p.0, p.2))).collect();
        chart.draw_series(std::iter::once(Polygon::new(band, c.mix(0.18)))).map_err(|x| e(&x))?;
        let label = format!("{} (median of {})", s.name, s.runs.len());
        chart
            .draw_series(LineSeries::new(d.iter().map(|p| (p.0, p.1)), c.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))
}

/// Draws named lines over a shared x axis into `out` (PNG).
pub fn lines(
    out: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    x: &[f64],
    ys: &[(&str, Vec<f64>)],
) -> Result<(), String> {
    register_font();
    let x0 = x.iter().copied().fold(f64::INFINITY, f64::min);
    let x1 = x.iter().copied().fold(f64::NEG_INFINITY, f64::max).max(x0 + 1e-6);
    let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in ys.iter().flat_map(|(_, v)| v) {
        y0 = y0.min(*v);
        y1 = y1.max(*v);
    }
    if !y0.is_finite() {
        return Err(format!("{}: no data", out.display()));
    }
    let pad = ((y1 - y0) * 0.08).max(1e-3);
    let e = |err: &dyn std::fmt::Display| format!("{}: {err}", out.display());
    let root = BitMapBackend::new(out, (900, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(|x| e(&x))?;
    chart.configure_mesh().x_desc(x_desc).y_desc(y_desc).label_style(("sans-serif", 14)).draw().map_err(|x| e(&x))?;
    for (i, (name, v)) in ys.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(x.iter().copied().zip(v.iter().copied()), c.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_band_over_runs() {
        let a = vec![(16.0, 1.0), (32.0, 3.0)];
        let b = vec![(16.0, 2.0), (32.0, 5.0)];
        let c = vec![(16.0, 9.0)];
        let s = summarize(&[a, b, c]);
        assert_eq!(s, vec![(16.0, 2.0, 1.0, 9.0), (32.0, 4.0, 3.0, 5.0)]);
    }

    #[test]
    fn writes_a_png() {
        let dir = std::env::temp_dir().join(format!("pmtg-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("curve.csv");
        std::fs::write(&csv, "iteration,rollouts,eval_return\n1,16,-5\n2,32,-3\n3,48,-1\n").unwrap();
        let out = dir.join("c.png");
        plot(&[parse_series(&format!("run={}", dir.display())).unwrap()], "eval_return", "test", &out).unwrap();
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert!(read_curve(&dir, "nope").unwrap_err().contains("no column \"nope\""));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
