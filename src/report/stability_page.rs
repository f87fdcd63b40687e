//! The stability suite's report page: a table per family (solver × precision: worst error and
//! residual while it succeeds, first failing parameter) and log–log plots of the error against
//! the family parameter.

use super::plots::{xy_plot, Series};
use super::write::plot_atomically;
use crate::project::write_atomically;
use crate::stability::{Row, Summary};
use plotters::style::RGBColor;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writes `stability.json`, `stability.md`, `stability.html` and one plot per family into `dir`.
pub fn write(dir: &Path, rows: &[Row], summaries: &[Summary]) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let json = serde_json::json!({ "summaries": summaries, "rows": rows });
    write_atomically(
        &dir.join("stability.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
    ];
    let mut families: Vec<&str> = Vec::new();
    for s in summaries {
        if !families.contains(&s.family.as_str()) {
            families.push(&s.family);
        }
    }
    let mut md = String::from("# catoptric stability suite\n\nEvery case is built backwards from a known reflection point; the truth is the reflection point of the rounded f64 inputs solved in double-double (`twofloat`). Error = |R − R*| / mirror size. A solver fails at a parameter when it does not return exactly the one solution within 1e-9 (f64) or 1e-3 (f32).\n\n");
    for (fi, fam) in families.iter().enumerate() {
        let _ = writeln!(md, "## {fam}\n\n| solver | precision | max error (while ok) | max law residual (rad) | first failure at | non-finite |\n|---|---|---|---|---|---|");
        for s in summaries.iter().filter(|s| s.family == *fam) {
            let _ = writeln!(
                md,
                "| {} | {} | {:.2e} | {:.2e} | {} | {} |",
                s.solver,
                s.precision,
                s.max_error,
                s.max_residual_rad,
                s.first_failure
                    .map_or("—".into(), |v| format!("{v:.0e} ({})", s.parameter)),
                s.non_finite
            );
        }
        let file = format!("stability_{fi}.png");
        let mut series = Vec::new();
        let names: Vec<String> = summaries
            .iter()
            .filter(|s| s.family == *fam && s.precision == "f64")
            .map(|s| s.solver.clone())
            .collect();
        for (k, solver) in names.iter().enumerate() {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.family == *fam && r.solver == *solver && r.precision == "f64")
                .map(|r| (r.parameter, r.error.max(1e-18)))
                .collect();
            series.push((format!("{solver} f64"), pts, colors[k % colors.len()]));
        }
        let series: Vec<Series> = series
            .iter()
            .map(|(n, p, c)| Series {
                name: n,
                points: p.clone(),
                color: *c,
                line: true,
            })
            .collect();
        let unit = summaries
            .iter()
            .find(|s| s.family == *fam)
            .map_or("", |s| s.parameter.as_str());
        plot_atomically(&dir.join(&file), |p| {
            xy_plot(p, fam, unit, "relative error (floor 1e-18)", &series, true)
        })?;
        let _ = writeln!(md, "\n![{fam}]({file})\n");
    }
    write_atomically(&dir.join("stability.md"), md.as_bytes())?;
    let mut html = String::from("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>catoptric stability</title><style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px}img{max-width:100%}</style></head><body>\n");
    for line in md.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            html += &format!("<h2>{h}</h2>\n");
        } else if let Some(h) = line.strip_prefix("# ") {
            html += &format!("<h1>{h}</h1>\n");
        } else if line.starts_with("![") {
            let src = &line[line.find("](").map_or(0, |k| k + 2)..line.len() - 1];
            html += &format!("<p><img src=\"{src}\" alt=\"plot\"></p>\n");
        } else if line.starts_with('|') {
            if line.contains("---") {
                continue;
            }
            html += "<table><tr>";
            for c in line.trim_matches('|').split('|') {
                html += &format!("<td>{}</td>", c.trim());
            }
            html += "</tr></table>\n";
        } else if !line.trim().is_empty() {
            html += &format!("<p>{line}</p>\n");
        }
    }
    html += "</body></html>\n";
    let index = dir.join("stability.html");
    write_atomically(&index, html.as_bytes())?;
    Ok(index)
}
