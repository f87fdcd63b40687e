//! Writes a [`Report`]: images, plots, CSV tables, `metrics.json`, `report.md` and a
//! self-contained `index.html` (images beside it), every file atomically.

use super::Report;
use crate::files::write_atomically;
use crate::scene::Scene;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn io(e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// A plot drawn into a temporary file, then renamed into place.
pub(crate) fn plot_atomically(
    path: &Path,
    draw: impl FnOnce(&Path) -> Result<(), Box<dyn std::error::Error>>,
) -> std::io::Result<()> {
    let tmp = path.with_extension(format!("tmp-{}.png", std::process::id()));
    draw(&tmp).map_err(io)?;
    std::fs::rename(&tmp, path)
}

fn csv_bytes<T: Serialize>(rows: impl IntoIterator<Item = T>) -> std::io::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(io)?;
    }
    w.into_inner().map_err(io)
}

#[derive(Serialize)]
struct LevelCsv {
    base_level: u32,
    vertices: u64,
    triangles_drawn: u64,
    displacement_px_mean: f64,
    displacement_px_median: f64,
    displacement_px_p95: f64,
    displacement_px_p99: f64,
    displacement_px_max: f64,
    crack_fraction: f64,
    frame_ms_median: f64,
    frame_ms_ci95_low: f64,
    frame_ms_ci95_high: f64,
    reflection_ms_median: f64,
}

#[derive(Serialize)]
struct HeadlineCsv<'a> {
    method: &'a str,
    setting: &'a str,
    displacement_px_p95: f64,
    frame_ms_median: f64,
    frame_ms_ci95_low: f64,
    frame_ms_ci95_high: f64,
    reflection_ms_median: Option<f64>,
}

/// Writes everything into `dir`; returns the path of `index.html`.
pub fn write_report(scene: &Scene, r: &Report, dir: &Path) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    super::figures::write_figures(r, dir)?;
    write_tables(r, dir)?;
    write_metrics(r, dir)?;
    let mut md = markdown(scene, r);
    if let Some(check) = &r.mitsuba {
        let section = check.section(dir)?;
        let at = md.find("## See also").unwrap_or(md.len());
        md.insert_str(at, &section);
    }
    write_atomically(&dir.join("report.md"), md.as_bytes())?;
    let index = dir.join("index.html");
    write_atomically(&index, html(r, &md).as_bytes())?;
    Ok(index)
}

/// `tessellation.csv`, `headline.csv` and `cpvv.csv`.
fn write_tables(r: &Report, dir: &Path) -> std::io::Result<()> {
    write_atomically(
        &dir.join("tessellation.csv"),
        &csv_bytes(r.levels.iter().map(|l| LevelCsv {
            base_level: l.base_level,
            vertices: l.vertices,
            triangles_drawn: l.triangles_drawn,
            displacement_px_mean: l.displacement_px.mean,
            displacement_px_median: l.displacement_px.median,
            displacement_px_p95: l.displacement_px.p95,
            displacement_px_p99: l.displacement_px.p99,
            displacement_px_max: l.displacement_px.max,
            crack_fraction: l.crack_fraction,
            frame_ms_median: 1e3 * l.frame_time.median_s,
            frame_ms_ci95_low: 1e3 * l.frame_time.ci95_low_s,
            frame_ms_ci95_high: 1e3 * l.frame_time.ci95_high_s,
            reflection_ms_median: 1e3 * l.reflection_time.median_s,
        }))?,
    )?;
    write_atomically(
        &dir.join("headline.csv"),
        &csv_bytes(r.headline.iter().map(|h| HeadlineCsv {
            method: h.method.name(),
            setting: &h.setting,
            displacement_px_p95: h.displacement_px_p95,
            frame_ms_median: 1e3 * h.frame_time.median_s,
            frame_ms_ci95_low: 1e3 * h.frame_time.ci95_low_s,
            frame_ms_ci95_high: 1e3 * h.frame_time.ci95_high_s,
            reflection_ms_median: h.reflection_time.map(|t| 1e3 * t.median_s),
        }))?,
    )?;
    write_atomically(
        &dir.join("cpvv.csv"),
        &csv_bytes(r.cpvv.iter().map(|c| CpvvCsv {
            frame: c.frame,
            vertices: c.vertices,
            projected: c.projected,
            projected_share: c.projected_share,
            stale_displacement_px_p95: c.stale_displacement_px.p95,
            stale_displacement_px_max: c.stale_displacement_px.max,
            displacement_p95_cpvv: c.displacement_p95_cpvv,
            displacement_p95_full: c.displacement_p95_full,
            crack_fraction_cpvv: c.crack_fraction_cpvv,
            crack_fraction_full: c.crack_fraction_full,
            project_ms_cpvv: 1e3 * c.project_time_cpvv_s,
            project_ms_full: 1e3 * c.project_time_full_s,
            frame_ms_cpvv: 1e3 * c.frame_time_cpvv_s,
            frame_ms_full: 1e3 * c.frame_time_full_s,
        }))?,
    )?;
    Ok(())
}

/// A row of `cpvv.csv`.
#[derive(Serialize)]
struct CpvvCsv {
    frame: u32,
    vertices: usize,
    projected: usize,
    projected_share: f64,
    stale_displacement_px_p95: f64,
    stale_displacement_px_max: f64,
    displacement_p95_cpvv: f64,
    displacement_p95_full: f64,
    crack_fraction_cpvv: f64,
    crack_fraction_full: f64,
    project_ms_cpvv: f64,
    project_ms_full: f64,
    frame_ms_cpvv: f64,
    frame_ms_full: f64,
}

/// `metrics.json`: the deterministic metrics, then the timings.
fn write_metrics(r: &Report, dir: &Path) -> std::io::Result<()> {
    #[derive(Serialize)]
    struct Json<'a> {
        metrics: &'a super::Metrics,
        timings: Timings<'a>,
    }
    #[derive(Serialize)]
    struct Timings<'a> {
        threads: usize,
        headline: &'a [super::HeadlineRow],
        fastest: &'a [super::Fastest],
        reference_bvh_build_s: f64,
        reference_rays_per_s: f64,
        speedup_frame_at_half_px: Option<f64>,
        speedup_reflection_at_half_px: Option<f64>,
        levels: &'a [super::LevelRow],
        cpvv: &'a [super::CpvvRow],
        /// The camera path: the headline's timings and ratios.
        path: &'a super::path::PathStudy,
    }
    let json = Json {
        metrics: &r.metrics,
        timings: Timings {
            threads: r.threads,
            headline: &r.headline,
            fastest: &r.fastest,
            reference_bvh_build_s: r.bvh_build_s,
            reference_rays_per_s: r.rays_per_s,
            speedup_frame_at_half_px: r.speedup_frame_at_half_px,
            speedup_reflection_at_half_px: r.speedup_reflection_at_half_px,
            levels: &r.levels,
            cpvv: &r.cpvv,
            path: &r.path,
        },
    };
    write_atomically(
        &dir.join("metrics.json"),
        &serde_json::to_vec_pretty(&json).map_err(io)?,
    )?;
    Ok(())
}

/// Four decimals, or three significant digits in scientific notation below 1e-3.
fn num(x: f64) -> String {
    if x != 0.0 && x.abs() < 1e-3 {
        format!("{x:.2e}")
    } else {
        format!("{x:.4}")
    }
}

fn ms(t: &crate::compare::Timing) -> String {
    format!(
        "{:.2} [{:.2}, {:.2}]",
        1e3 * t.median_s,
        1e3 * t.ci95_low_s,
        1e3 * t.ci95_high_s
    )
}

/// The Markdown report (also the body of the HTML one).
fn markdown(scene: &Scene, r: &Report) -> String {
    let mut s = String::new();
    md_intro(&mut s, scene, r);
    md_accuracy(&mut s, r);
    md_verdicts(&mut s, r);
    s.push_str(&r.path.markdown());
    md_still_frame(&mut s, r);
    md_sweep(&mut s, scene, r);
    md_cpvv(&mut s, scene, r);
    md_see_also(&mut s, r);
    s
}

/// The title, the frame and mirror, the effects and the camera path's summary; the renders.
fn md_intro(s: &mut String, scene: &Scene, r: &Report) {
    let m = &r.metrics;
    let _ = writeln!(s, "# catoptric report — {}\n", m.scene);
    let _ = writeln!(
        s,
        "{} × {} px, frame 0 of {}; mirror: {:?} ({:?} face); {} virtual vertices ({} CPVV); {} threads.\n",
        m.resolution[0], m.resolution[1], m.frames, scene.mirror.quadric.kind(), scene.mirror.face, m.virtual_vertices, m.cpvv_vertices, r.threads
    );
    let effects = if m.effects_simulated.is_empty() {
        "none (flat colours, static scene)".to_string()
    } else {
        m.effects_simulated.join(", ")
    };
    let _ = writeln!(s, "**Effects simulated:** {effects}.\n");
    s.push_str(&r.path.summary());
    let _ = writeln!(s, "## Renders\n\nForward projection (left), ray-traced reference at pixel centres (middle), |difference| × 4 (right).\n\n![side by side](side_by_side.png)\n");
    let _ = writeln!(
        s,
        "Reference with {} stratified samples per pixel:\n\n![reference spp](reference_spp.png)\n",
        r.reference_spp
    );
}

/// The forward renderer's accuracy at the scene's settings: the error table, the pixel and vertex counts, the error images, painter's occlusion.
fn md_accuracy(s: &mut String, r: &Report) {
    let m = &r.metrics;
    let c = &r.metrics.main;
    let _ = writeln!(
        s,
        "## Accuracy of the forward renderer (scene settings, exact occlusion)\n"
    );
    let _ = writeln!(
        s,
        "| metric | mean | median | p95 | p99 | max |\n|---|---|---|---|---|---|"
    );
    let row = |n: &str, st: &crate::compare::Stats| {
        format!(
            "| {n} | {} | {} | {} | {} | {} |",
            num(st.mean),
            num(st.median),
            num(st.p95),
            num(st.p99),
            num(st.max)
        )
    };
    let rows: [(&str, &crate::compare::Stats); 9] = [
        ("displacement error (px)", &c.displacement_px),
        ("source-point error (scene units)", &c.source_error),
        (
            "per-vertex R error vs reference solver (px)",
            &m.vertices.error_px,
        ),
        (
            "per-vertex R error (scene units)",
            &m.vertices.error_scene_units,
        ),
        (
            "per-vertex law residual (rad)",
            &m.vertices.law_residual_rad,
        ),
        (
            "per-vertex predicted error (px, condition estimate)",
            &m.vertices.predicted_error_px,
        ),
        (
            "per-vertex R error, f32 strategy (px)",
            &m.vertices_f32.error_px,
        ),
        (
            "per-vertex predicted error, f32 strategy (px)",
            &m.vertices_f32.predicted_error_px,
        ),
        (
            "reference's own displacement (px, sanity)",
            &m.reference_self_displacement_px,
        ),
    ];
    for (name, st) in rows {
        let _ = writeln!(s, "{}", row(name, st));
    }
    s.push('\n');
    let _ = writeln!(
        s,
        "Mirror pixels {}: cracks {} ({:.2} %), spurious {} ({:.2} %), object mismatch {} ({:.2} %), mask mismatch {}; colour within 0.01 on {:.2} %, geometry right but colour off {} (of them {} by the single-bounce rule); drawn points with no exact reflection {}. Colour: PSNR {:.1} dB (image), {:.1} dB (mirror), SSIM {:.4}, ꟻLIP mean {:.4} (image), {:.4} (mirror). Per-vertex solution-count mismatches: {} of {}; flagged unreliable by the condition estimate (predicted image error > {} px): {} in f64, {} with the f32 strategy, which re-solved {:.1} % of the vertices in f64 and kept {:.1} % of the checked vertices within their predicted error.\n",
        c.mirror_pixels, c.cracks, 100.0 * c.crack_fraction, c.spurious, 100.0 * c.spurious_fraction, c.object_mismatch, 100.0 * c.object_mismatch_fraction, c.mask_mismatch, 100.0 * c.colour_agree_fraction, c.colour_only, c.colour_only_second_bounce, c.unprojectable, c.psnr_image_db, c.psnr_mirror_db, c.ssim_image, c.flip_image_mean, c.flip_mirror_mean, m.vertices.count_mismatch, m.vertices.vertices,
        crate::reflect::condition::UNRELIABLE_IMAGE_ERROR_PX, m.vertices.unreliable, m.vertices_f32.unreliable, 100.0 * m.f32_fallback_share, 100.0 * m.vertices_f32.within_prediction
    );
    let _ = writeln!(s, "Displacement error per pixel (dark grey: no drawn point):\n\n![displacement](displacement_heatmap.png)\n\n![scale](displacement_scale.png)\n");
    let _ = writeln!(s, "ꟻLIP perceptual difference, forward against reference (magma: black 0, yellow-white 1):\n\n![flip](flip.png)\n");
    let _ = writeln!(s, "Coverage errors (red: cracks, blue: spurious, yellow: object mismatch; geometry right but colour off by more than 0.01: magenta shading, cyan the single-bounce rule; grey: correct):\n\n![coverage](coverage.png)\n");
    let _ = writeln!(s, "Source-point error:\n\n![source error](source_error_heatmap.png)\n\n![scale](source_error_scale.png)\n");
    let _ = writeln!(
        s,
        "Painter's occlusion instead of exact: p95 displacement {:.4} px, object mismatch {:.2} %, cracks {:.2} %.\n",
        m.painter.displacement_px.p95, 100.0 * m.painter.object_mismatch_fraction, 100.0 * m.painter.crack_fraction
    );
}

/// The scene's `[expect]` verdicts.
fn md_verdicts(s: &mut String, r: &Report) {
    let m = &r.metrics;
    if !m.verdicts.is_empty() {
        let _ = writeln!(s, "## `[expect]` verdicts\n\n| bound | kind | limit | measured | verdict |\n|---|---|---|---|---|");
        for v in &m.verdicts {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.4} | {} |",
                v.name,
                v.kind,
                v.bound,
                v.measured,
                if v.pass { "PASS" } else { "**FAIL**" }
            );
        }
        let _ = writeln!(s);
    }
}

/// What accuracy costs in time on the still frame: the headline table, the fastest settings, the reference's speed.
fn md_still_frame(s: &mut String, r: &Report) {
    let _ = writeln!(s, "## What accuracy costs in time, still frame\n\nFrame 0 rendered again and again: median frame time with its 95 % interval over the repeats (ms). Not a real run's cost: the error rule's refinement for this view was done before the first repeat and is not timed; the reference's BVH update for what moves is timed in every repeat. The reflection update is projection + rasterisation of the mirror region.\n");
    let _ = writeln!(s, "| method | setting | p95 displacement (px) | frame (ms) | reflection update (ms) |\n|---|---|---|---|---|");
    for h in &r.headline {
        let _ = writeln!(
            s,
            "| {} | {} | {:.4} | {} | {} |",
            h.method,
            h.setting,
            h.displacement_px_p95,
            ms(&h.frame_time),
            h.reflection_time.as_ref().map_or("—".into(), ms)
        );
    }
    let _ = writeln!(
        s,
        "\nGPU rows (`forward-gpu`: projection kernel and rasteriser on the GPU, shading on the CPU; f32, or refined in double-f32): {}.\n",
        r.gpu
    );
    for f in &r.fastest {
        let _ = writeln!(
            s,
            "- still frame, fastest with p95 ≤ {} px: {}",
            f.bound_px,
            f.describe()
        );
    }
    match (r.speedup_frame_at_half_px, r.speedup_reflection_at_half_px) {
        (Some(a), Some(b)) => {
            let _ = writeln!(s, "- still frame, reference time / forward time at p95 ≤ 0.5 px: whole frame {a:.2}×, reflection update against the whole reference frame {b:.2}×");
        }
        _ => {
            let _ = writeln!(s, "- still frame: no forward setting reached p95 ≤ 0.5 px");
        }
    }
    let _ = writeln!(
        s,
        "- reference: static BVH built once in {:.2} ms, {:.2} M rays/s\n",
        1e3 * r.bvh_build_s,
        r.rays_per_s / 1e6
    );
    let _ = writeln!(s, "![pareto](pareto.png)\n");
}

/// The tessellation sweep and the error rule.
fn md_sweep(s: &mut String, scene: &Scene, r: &Report) {
    let m = &r.metrics;
    let _ = writeln!(s, "## Tessellation sweep\n\nMean displacement ∝ h^k with **k = {:.2}** (h = 1/base level; least squares on the log–log points).\n", m.tessellation_rate_k);
    if !r.left_out_levels.is_empty() {
        let cap = scene.tessellation.vertex_cap;
        let (over_cap, over_budget): (Vec<u32>, Vec<u32>) = r
            .left_out_levels
            .iter()
            .partition(|&&l| crate::tessellate::vertex_estimate(&scene.with_base_level(l)) > cap);
        if !over_cap.is_empty() {
            let _ = writeln!(s, "Base levels {over_cap:?} left out: their meshes would exceed `tessellation.vertex_cap` ({cap}).\n");
        }
        if !over_budget.is_empty() {
            let _ = writeln!(s, "Base levels {over_budget:?} left out: the report would hold more than the memory budget of {} with them (`--max-memory` raises it).\n", crate::limits::size(crate::limits::budget()));
        }
    }
    let _ = writeln!(s, "| base level | vertices | mean (px) | p95 (px) | p99 (px) | max (px) | cracks | frame (ms) | reflection (ms) |\n|---|---|---|---|---|---|---|---|---|");
    // A sweep row's cells after its setting.
    let cells = |l: &super::LevelRow| {
        format!(
            "{} | {:.4} | {:.4} | {:.4} | {:.4} | {:.2} % | {} | {} |",
            l.vertices,
            l.displacement_px.mean,
            l.displacement_px.p95,
            l.displacement_px.p99,
            l.displacement_px.max,
            100.0 * l.crack_fraction,
            ms(&l.frame_time),
            ms(&l.reflection_time)
        )
    };
    for l in &r.levels {
        let _ = writeln!(s, "| {} | {}", l.base_level, cells(l));
    }
    let _ = writeln!(s, "\n![tessellation](tessellation.png)\n");
    if !r.error_rule.is_empty() {
        let _ = writeln!(s, "## The error rule\n\nEvery piece at the base level, then refined for the camera at frame 0 where the exact image of an edge's midpoint (or a triangle's centre) lies more than `target_px` from the interpolated one, and along outlines while a pixel centre lies between an edge's drawn and exact image (`tessellate::refine`). From the scene's base level ({}) and, where lower, from the sweep's coarsest: fewer vertices, but a feature of the reflection that no lattice sample sees can be missed.\n", scene.tessellation.base_level);
        let _ = writeln!(s, "| from base level | target (px) | vertices | mean (px) | p95 (px) | p99 (px) | max (px) | cracks | frame (ms) | reflection (ms) |\n|---|---|---|---|---|---|---|---|---|---|");
        for l in &r.error_rule {
            let _ = writeln!(
                s,
                "| {} | {} | {}",
                l.base_level,
                l.target_px.unwrap_or(0.0),
                cells(l)
            );
        }
        let _ = writeln!(s, "\n![rules](rules.png)\n");
    }
}

/// CPVV over the camera path.
fn md_cpvv(s: &mut String, scene: &Scene, r: &Report) {
    if !r.cpvv.is_empty() {
        let _ = writeln!(s, "## CPVV over the camera path\n\nRefresh every {} frames{}; stale vertices keep the reflection point of their last projection.\n", scene.cpvv.refresh_every, if scene.cpvv.move_threshold > 0.0 { format!(" or when the camera moves more than {}", scene.cpvv.move_threshold) } else { String::new() });
        let _ = writeln!(s, "| frame | re-projected | stale displacement p95 / max (px) | p95 CPVV / full (px) | cracks CPVV / full | projection CPVV / full (ms) |\n|---|---|---|---|---|---|");
        for c in &r.cpvv {
            let _ = writeln!(s, "| {} | {} ({:.1} %) | {:.3} / {:.3} | {:.3} / {:.3} | {:.2} % / {:.2} % | {:.2} / {:.2} |", c.frame, c.projected, 100.0 * c.projected_share, c.stale_displacement_px.p95, c.stale_displacement_px.max, c.displacement_p95_cpvv, c.displacement_p95_full, 100.0 * c.crack_fraction_cpvv, 100.0 * c.crack_fraction_full, 1e3 * c.project_time_cpvv_s, 1e3 * c.project_time_full_s);
        }
        let _ = writeln!(
            s,
            "\n![cpvv error](cpvv_error.png)\n\n![cpvv speed](cpvv_speed.png)\n"
        );
    }
}

/// The stability suite, the condition estimate's tracking, the Mitsuba check and the files.
fn md_see_also(s: &mut String, r: &Report) {
    let _ = writeln!(s, "## See also\n\n- [The solvers' stability suite](stability/stability.html): hard-case families swept to their limits, every solver in f64, f32 and the f32 strategy against a double-double truth, with the measured bands (`catoptric stability` writes it alone).");
    for t in &r.stability_tracking {
        let _ = writeln!(s, "- Condition estimate, {}: observed error ≤ predicted in {:.1} % of {} cases, median observed/predicted 10^{:.2}, log–log correlation {:.2}.", t.precision, 100.0 * t.within_prediction, t.rows, t.log10_ratio_median, t.correlation);
    }
    let _ = writeln!(s, "- The Mitsuba 3 cross-check: `scripts/mitsuba_check.py` writes `reports/<scene>/mitsuba/summary.json`.\n");
    let _ = writeln!(s, "## Files\n\n`metrics.json` (deterministic metrics, then timings), `headline.csv`, `tessellation.csv`, `cpvv.csv`, the PNG images above.\n");
}

fn html(r: &Report, md: &str) -> String {
    markdown_to_html(&format!("catoptric — {}", r.metrics.scene), md)
}

/// A small Markdown-to-HTML conversion for catoptric's own Markdown (headings, paragraphs,
/// tables, lists, images, links, bold and code), so that the HTML says exactly what the Markdown
/// says.
pub(crate) fn markdown_to_html(title: &str, md: &str) -> String {
    let mut body = String::new();
    let inline = |t: &str| -> String {
        let mut out = String::new();
        let esc = t
            .replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;");
        let mut bold = false;
        let mut code = false;
        let mut chars = esc.chars().peekable();
        while let Some(ch) = chars.next() {
            if ch == '*' && chars.peek() == Some(&'*') {
                chars.next();
                out += if bold { "</b>" } else { "<b>" };
                bold = !bold;
            } else if ch == '`' {
                out += if code { "</code>" } else { "<code>" };
                code = !code;
            } else if ch == '[' && !code {
                // A link `[text](href)`; anything else is literal.
                let rest: String = chars.clone().collect();
                let link = rest.find("](").and_then(|k| {
                    let close = rest[k + 2..].find(')')?;
                    Some((
                        rest[..k].to_string(),
                        rest[k + 2..k + 2 + close].to_string(),
                    ))
                });
                match link {
                    Some((text, href)) if !text.contains('[') => {
                        out += &format!("<a href=\"{href}\">{text}</a>");
                        for _ in 0..text.chars().count() + href.chars().count() + 3 {
                            chars.next();
                        }
                    }
                    _ => out.push(ch),
                }
            } else {
                out.push(ch);
            }
        }
        out
    };
    let lines: Vec<&str> = md.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i];
        if let Some(h) = l.strip_prefix("## ") {
            body += &format!("<h2>{}</h2>\n", inline(h));
        } else if let Some(h) = l.strip_prefix("# ") {
            body += &format!("<h1>{}</h1>\n", inline(h));
        } else if l.starts_with("![") {
            let alt = &l[2..l.find("](").unwrap_or(2)];
            let src = &l[l.find("](").map_or(0, |k| k + 2)..l.len().saturating_sub(1)];
            body += &format!("<p><img src=\"{src}\" alt=\"{alt}\"></p>\n");
        } else if l.starts_with('|') {
            body += "<table>\n";
            let mut header = true;
            while i < lines.len() && lines[i].starts_with('|') {
                let cells: Vec<&str> = lines[i]
                    .trim_matches('|')
                    .split('|')
                    .map(str::trim)
                    .collect();
                if cells.iter().all(|c| c.chars().all(|ch| ch == '-')) {
                    i += 1;
                    continue;
                }
                let tag = if header { "th" } else { "td" };
                body += "<tr>";
                for c in cells {
                    body += &format!("<{tag}>{}</{tag}>", inline(c));
                }
                body += "</tr>\n";
                header = false;
                i += 1;
            }
            body += "</table>\n";
            continue;
        } else if let Some(item) = l.strip_prefix("- ") {
            body += &format!("<ul><li>{}</li></ul>\n", inline(item));
        } else if !l.trim().is_empty() {
            body += &format!("<p>{}</p>\n", inline(l));
        }
        i += 1;
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{title}</title>\n<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}}table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}th{{background:#f3f3f3}}td:first-child,td:nth-child(2){{text-align:left}}img{{max-width:100%;image-rendering:pixelated}}code{{background:#f3f3f3}}</style></head>\n<body>\n{body}</body></html>\n"
    )
}
