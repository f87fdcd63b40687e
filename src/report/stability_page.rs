//! The stability suite's report page: how the condition estimate tracks the observed error, the
//! f32 strategy, a table per family (solver × arithmetic: median and worst error and residual
//! while it succeeds, the parameter values where it fails — the measured band) and log–log plots
//! of the error against the family parameter.

use super::plots::{xy_plot, Series};
use super::write::{markdown_to_html, plot_atomically};
use crate::files::write_atomically;
use crate::stability::{Results, Row, Summary, F32_CHECKED_MAX_ERROR};
use plotters::style::RGBColor;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
];

/// The families in catalogue order.
fn families(summaries: &[Summary]) -> Vec<&str> {
    let mut out: Vec<&str> = Vec::new();
    for s in summaries {
        if !out.contains(&s.family.as_str()) {
            out.push(&s.family);
        }
    }
    out
}

/// The measured band of one row of the table: where the solver failed.
fn band(s: &Summary) -> String {
    match s.failed_at.as_slice() {
        [] => "—".into(),
        all if all.len() <= 4 => all
            .iter()
            .map(|v| format!("{v:.0e}"))
            .collect::<Vec<_>>()
            .join(", "),
        all => format!(
            "{} values, from {:.0e} (first) to {:.0e}",
            all.len(),
            all[0],
            all[all.len() - 1]
        ),
    }
}

fn sci(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2e}")
    } else {
        "—".into()
    }
}

/// The Markdown of the page (images named `stability_<k>.png`).
fn markdown(results: &Results) -> String {
    let mut md = format!("# catoptric stability suite\n\nEvery case is built backwards from a known reflection point (or, for the concave families, all roots are found by a double-double scan of the sphere's great circle); the truth is the reflection point set of the rounded f64 inputs solved in double-double (`double_double::Dd`). Error = worst |R − R*| / mirror size over the true points. A solver fails at a parameter value when it does not return exactly the true points (and the ring, where there is one) within 1e-9 (f64), 1e-3 (f32) or {F32_CHECKED_MAX_ERROR:.0e} (f32→f64); a degenerate answer stands for the true points on its rings.\n\n");
    let _ = writeln!(md, "## How the condition estimate tracks the observed error\n\nEach returned point carries a first-order error estimate (implicit-function sensitivity × unit roundoff, `reflect::condition`). Over the rows that succeed with a nonzero error:\n\n| arithmetic | rows | exact rows | median log₁₀(observed/predicted) | p05 | p95 | max | observed ≤ predicted | correlation (log–log) |\n|---|---|---|---|---|---|---|---|---|");
    for t in &results.tracking {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} % | {:.3} |",
            t.precision,
            t.rows,
            t.exact_rows,
            t.log10_ratio_median,
            t.log10_ratio_p05,
            t.log10_ratio_p95,
            t.log10_ratio_max,
            100.0 * t.within_prediction,
            t.correlation
        );
    }
    let fallback: usize = results
        .summaries
        .iter()
        .filter(|s| s.precision == "f32→f64")
        .map(|s| s.fell_back)
        .sum();
    let checked: usize = results
        .rows
        .iter()
        .filter(|r| r.precision == "f32→f64")
        .count();
    let _ = writeln!(md, "\n## The f32 strategy\n\nPure f32 loses accuracy in proportion to the condition number (see the f32 rows below), and at grazing incidence it stops converging. catoptric therefore solves in f32 and re-solves in f64 every point whose predicted error exceeds the caller's bound (here {F32_CHECKED_MAX_ERROR:.0e} of the mirror size; the forward renderer uses a tenth of the tightest pixel bound) or that did not converge (`reflect::solve_f32_checked`). Here {fallback} of {checked} solves fell back to f64.\n");
    for (fi, fam) in families(&results.summaries).iter().enumerate() {
        let _ = writeln!(md, "## {fam}\n\n| solver | arithmetic | median error | max error (while ok) | max law residual (rad) | fails at (the band) | non-finite |\n|---|---|---|---|---|---|---|");
        for s in results.summaries.iter().filter(|s| s.family == *fam) {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} |",
                s.solver,
                s.precision,
                sci(s.median_error),
                sci(s.max_error),
                sci(s.max_residual_rad),
                band(s),
                s.non_finite
            );
        }
        let _ = writeln!(md, "\n![{fam}](stability_{fi}.png)\n");
    }
    md
}

/// The plot of one family: the f64 error of every solver (lines), the f32 error (points) and
/// the f32 error the condition estimate predicts for the polynomial solver.
fn plot(path: &Path, fam: &str, unit: &str, rows: &[Row]) -> std::io::Result<()> {
    let solvers: Vec<String> = {
        let mut v: Vec<String> = Vec::new();
        for r in rows.iter().filter(|r| r.family == fam) {
            if !v.contains(&r.solver) {
                v.push(r.solver.clone());
            }
        }
        v
    };
    let pick = |solver: &str, precision: &str, predicted: bool| -> Vec<(f64, f64)> {
        rows.iter()
            .filter(|r| r.family == fam && r.solver == solver && r.precision == precision)
            .map(|r| {
                let y = if predicted {
                    r.predicted_error
                } else {
                    r.error
                };
                // Exact answers sit on the floor; failures (NaN) are left out, not drawn as exact.
                (r.parameter, if y.is_nan() { y } else { y.max(1e-18) })
            })
            .collect()
    };
    // (name, points, colour, drawn as a line)
    type Named = (String, Vec<(f64, f64)>, RGBColor, bool);
    let mut named: Vec<Named> = Vec::new();
    for (k, solver) in solvers.iter().enumerate() {
        named.push((
            format!("{solver} f64"),
            pick(solver, "f64", false),
            COLORS[k % 4],
            true,
        ));
        named.push((
            format!("{solver} f32"),
            pick(solver, "f32", false),
            COLORS[k % 4],
            false,
        ));
    }
    named.push((
        "predicted f32 (polynomial)".into(),
        pick("polynomial", "f32", true),
        RGBColor(120, 120, 120),
        true,
    ));
    let series: Vec<Series> = named
        .iter()
        .map(|(n, p, c, line)| Series {
            name: n,
            points: p.clone(),
            color: *c,
            line: *line,
            labels: &[],
        })
        .collect();
    plot_atomically(path, |p| {
        xy_plot(p, fam, unit, "relative error (floor 1e-18)", &series, true)
    })
}

/// Writes `stability.json`, `stability.md`, `stability.html` and one plot per family into `dir`.
pub fn write(dir: &Path, results: &Results) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    write_atomically(
        &dir.join("stability.json"),
        serde_json::to_string_pretty(results)?.as_bytes(),
    )?;
    for (fi, fam) in families(&results.summaries).iter().enumerate() {
        let unit = results
            .summaries
            .iter()
            .find(|s| s.family == *fam)
            .map_or("", |s| s.parameter.as_str());
        plot(
            &dir.join(format!("stability_{fi}.png")),
            fam,
            unit,
            &results.rows,
        )?;
    }
    let md = markdown(results);
    write_atomically(&dir.join("stability.md"), md.as_bytes())?;
    let index = dir.join("stability.html");
    write_atomically(
        &index,
        markdown_to_html("catoptric — stability suite", &md).as_bytes(),
    )?;
    Ok(index)
}
