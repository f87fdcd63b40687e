//! The report's pictures: the renders and error images of frame 0, and the plots (tessellation,
//! rules, the accuracy–time Pareto plot, CPVV along the path), each written atomically.

use super::path::Method;
use super::plots::{colour_bar, xy_plot, Series};
use super::write::plot_atomically;
use super::{images, LevelRow, Report};
use crate::compare::Stats;
use crate::frame::write_png;
use plotters::style::RGBColor;
use std::path::Path;

const BLUE: RGBColor = RGBColor(31, 119, 180);
const ORANGE: RGBColor = RGBColor(255, 127, 14);
const GREEN: RGBColor = RGBColor(44, 160, 44);
const RED: RGBColor = RGBColor(214, 39, 40);

/// A series drawn as a line, without point labels.
fn line(name: &str, points: Vec<(f64, f64)>, color: RGBColor) -> Series<'_> {
    Series {
        name,
        points,
        color,
        line: true,
        labels: &[],
    }
}

/// Every picture of the report into `dir`.
pub(super) fn write_figures(r: &Report, dir: &Path) -> std::io::Result<()> {
    write_images(r, dir)?;
    plot_tessellation(r, dir)?;
    plot_rules(r, dir)?;
    plot_pareto(r, dir)?;
    plot_cpvv(r, dir)
}

/// Frame 0's renders, their difference, and the error images with their colour scales.
fn write_images(r: &Report, dir: &Path) -> std::io::Result<()> {
    let Some((fwd, reference, reference_spp, err)) = &r.frames else {
        return Ok(());
    };
    let m = &r.metrics;
    let (w, h) = (fwd.width, fwd.height);
    write_png(&dir.join("forward.png"), &fwd.rgb8())?;
    write_png(&dir.join("reference.png"), &reference.rgb8())?;
    write_png(&dir.join("reference_spp.png"), &reference_spp.rgb8())?;
    let diff = images::difference(fwd, reference);
    write_png(&dir.join("difference.png"), &diff)?;
    write_png(
        &dir.join("side_by_side.png"),
        &images::side_by_side(&[&fwd.rgb8(), &reference.rgb8(), &diff]),
    )?;
    let dmax = m.main.displacement_px.p99.max(0.25);
    write_png(
        &dir.join("displacement_heatmap.png"),
        &images::heatmap(w, h, &err.displacement_px, dmax),
    )?;
    plot_atomically(&dir.join("displacement_scale.png"), |p| {
        colour_bar(p, dmax, "displacement error (px)")
    })?;
    // ꟻLIP's own error visualisation (magma colour map, 0 black → 1 yellow-white).
    let flip_rgb = nv_flip::FlipImageFloat::with_data(w, h, &err.flip)
        .apply_color_lut(&nv_flip::magma_lut())
        .to_vec();
    let flip_img = image::RgbImage::from_raw(w, h, flip_rgb).expect("FLIP image size");
    write_png(&dir.join("flip.png"), &flip_img)?;
    let smax = m.main.source_error.p99.max(1e-6);
    write_png(
        &dir.join("source_error_heatmap.png"),
        &images::heatmap(w, h, &err.source_error, smax),
    )?;
    plot_atomically(&dir.join("source_error_scale.png"), |p| {
        colour_bar(p, smax, "source-point error (scene units)")
    })?;
    write_png(
        &dir.join("coverage.png"),
        &images::coverage_map(w, h, &err.coverage, &reference.mirror),
    )
}

/// `tessellation.png`: the displacement's mean, p95, p99 and max against the base level.
fn plot_tessellation(r: &Report, dir: &Path) -> std::io::Result<()> {
    let of = |pick: fn(&Stats) -> f64| -> Vec<(f64, f64)> {
        r.levels
            .iter()
            .map(|l| (l.base_level as f64, pick(&l.displacement_px)))
            .collect()
    };
    plot_atomically(&dir.join("tessellation.png"), |p| {
        xy_plot(
            p,
            &format!(
                "Displacement error vs tessellation (mean ∝ h^{:.2})",
                r.metrics.tessellation_rate_k
            ),
            "base tessellation level (cells per side)",
            "displacement error (px)",
            &[
                line("mean", of(|s| s.mean), BLUE),
                line("p95", of(|s| s.p95), ORANGE),
                line("p99", of(|s| s.p99), GREEN),
                line("max", of(|s| s.max), RED),
            ],
            true,
        )
    })
}

/// `rules.png` (where the error rule ran): p95 against virtual vertices, the distance rule's
/// base levels beside the error rule's targets from each base level.
fn plot_rules(r: &Report, dir: &Path) -> std::io::Result<()> {
    if r.error_rule.is_empty() {
        return Ok(());
    }
    // The base levels the error rule started from, in the report's order.
    let mut error_levels: Vec<(u32, String)> = Vec::new();
    for l in &r.error_rule {
        if !error_levels.iter().any(|e| e.0 == l.base_level) {
            let name = format!("error rule from base level {} (targets)", l.base_level);
            error_levels.push((l.base_level, name));
        }
    }
    let by_vertices = |rows: &mut dyn Iterator<Item = &LevelRow>| {
        let mut v: Vec<(f64, f64)> = rows
            .map(|l| (l.vertices as f64, l.displacement_px.p95))
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    };
    let mut series = vec![line(
        "distance rule (base levels)",
        by_vertices(&mut r.levels.iter()),
        BLUE,
    )];
    for ((level, name), color) in error_levels.iter().zip([ORANGE, GREEN, RED]) {
        let mut rows = r.error_rule.iter().filter(|l| l.base_level == *level);
        series.push(line(name, by_vertices(&mut rows), color));
    }
    plot_atomically(&dir.join("rules.png"), |p| {
        xy_plot(
            p,
            "p95 displacement against virtual vertices",
            "virtual vertices",
            "p95 displacement (px)",
            &series,
            true,
        )
    })
}

/// `pareto.png`: every headline setting's p95 displacement against its frame time.
fn plot_pareto(r: &Report, dir: &Path) -> std::io::Result<()> {
    let rows = |method: Method| r.headline.iter().filter(move |h| h.method == method);
    let labels = |method| -> Vec<String> { rows(method).map(|h| h.label.clone()).collect() };
    let points = |method, floor: f64| -> Vec<(f64, f64)> {
        rows(method)
            .map(|h| {
                (
                    1e3 * h.frame_time.median_s,
                    h.displacement_px_p95.max(floor),
                )
            })
            .collect()
    };
    let (fwd_labels, gpu_labels) = (labels(Method::Forward), labels(Method::ForwardGpu));
    let labelled = |name, points, color, labels| Series {
        name,
        points,
        color,
        line: false,
        labels,
    };
    let series = [
        labelled(
            "forward settings",
            points(Method::Forward, 0.0),
            BLUE,
            &fwd_labels[..],
        ),
        labelled(
            "forward, GPU",
            points(Method::ForwardGpu, 0.0),
            GREEN,
            &gpu_labels[..],
        ),
        // The reference is exact: drawn at the floor of the axis (1e-3 px) for visibility.
        labelled(
            "reference (exact; shown at 1e-3 px)",
            points(Method::Reference, 1e-3),
            RED,
            &[],
        ),
    ];
    plot_atomically(&dir.join("pareto.png"), |p| {
        xy_plot(
            p,
            "What accuracy costs in time (p95 displacement vs frame time)",
            "frame time (ms, median)",
            "p95 displacement error (px)",
            &series,
            true,
        )
    })
}

/// `cpvv_error.png` and `cpvv_speed.png` (where CPVV ran along the path): the error and the
/// work per frame.
fn plot_cpvv(r: &Report, dir: &Path) -> std::io::Result<()> {
    if r.cpvv.is_empty() {
        return Ok(());
    }
    let per_frame = |f: fn(&super::CpvvRow) -> f64| -> Vec<(f64, f64)> {
        r.cpvv.iter().map(|c| (c.frame as f64, f(c))).collect()
    };
    let error = [
        line(
            "stale vertices, p95",
            per_frame(|c| c.stale_displacement_px.p95),
            RED,
        ),
        line(
            "frame p95, CPVV",
            per_frame(|c| c.displacement_p95_cpvv),
            ORANGE,
        ),
        line(
            "frame p95, full projection",
            per_frame(|c| c.displacement_p95_full),
            BLUE,
        ),
    ];
    plot_atomically(&dir.join("cpvv_error.png"), |p| {
        xy_plot(
            p,
            "CPVV over the camera path: error per frame",
            "frame",
            "displacement error (px)",
            &error,
            false,
        )
    })?;
    let speed = [
        line(
            "share of vertices re-projected",
            per_frame(|c| c.projected_share),
            BLUE,
        ),
        line(
            "projection speed-up vs full",
            per_frame(|c| c.project_time_full_s / c.project_time_cpvv_s.max(1e-12)),
            GREEN,
        ),
    ];
    plot_atomically(&dir.join("cpvv_speed.png"), |p| {
        xy_plot(
            p,
            "CPVV over the camera path: work per frame",
            "frame",
            "share / speed-up",
            &speed,
            false,
        )
    })
}
