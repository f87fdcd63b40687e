//! The Mitsuba 3 cross-check in the report: `scripts/mitsuba_check.py` writes `summary.json` and
//! its images into a directory; `catoptric report --mitsuba DIR` (or, without the flag, the
//! script's default `OUT/<scene>/mitsuba/` when it exists) reads them, copies the images beside
//! the report and adds a section with the verdicts and the timings.

use crate::files::write_atomically;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The images of the check the report shows, when present.
const IMAGES: [(&str, &str); 6] = [
    ("mitsuba.png", "Mitsuba 3"),
    (
        "difference_reference.png",
        "Absolute difference catoptric reference − Mitsuba, × 4",
    ),
    (
        "colour_failures_reference.png",
        "colour test rejections, reference (red)",
    ),
    (
        "colour_failures_forward.png",
        "colour test rejections, forward (red)",
    ),
    ("lit_mitsuba.png", "Lit view through Mitsuba's scene"),
    (
        "lit_rejections_reference.png",
        "lit view rejections, reference (orange: explained, red: unexplained)",
    ),
];

/// A loaded check.
#[derive(Clone, Debug)]
pub struct MitsubaCheck {
    pub dir: PathBuf,
    pub summary: Value,
}

/// Why a check could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum MitsubaError {
    #[error("{path}: not found (run scripts/mitsuba_check.py first, see README)")]
    Missing { path: String },
    #[error("{path}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}:{line}:{column}: not a Mitsuba check summary: {message}")]
    Malformed {
        path: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{path}: field `{field}` is missing or not {kind}")]
    Field {
        path: String,
        field: &'static str,
        kind: &'static str,
    },
}

/// A field the section needs: its name, its kind (for the message) and the test of that kind.
type Field = (&'static str, &'static str, fn(&Value) -> bool);

const REQUIRED: [Field; 6] = [
    ("mirror", "a string", Value::is_string),
    ("mirror_pixels", "a number", Value::is_number),
    (
        "same_object_and_point_fraction",
        "a number",
        Value::is_number,
    ),
    ("point_tolerance", "a number", Value::is_number),
    (
        "colour_reference_failing_tests",
        "a number",
        Value::is_number,
    ),
    ("pass", "a boolean", Value::is_boolean),
];

impl MitsubaCheck {
    /// Reads `dir/summary.json` and checks that it has the fields the report shows.
    pub fn load(dir: &Path) -> Result<Self, MitsubaError> {
        let path = dir.join("summary.json");
        let shown = path.display().to_string();
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(MitsubaError::Missing { path: shown })
            }
            Err(source) => {
                return Err(MitsubaError::Read {
                    path: shown,
                    source,
                })
            }
        };
        let summary: Value = serde_json::from_str(&text).map_err(|e| MitsubaError::Malformed {
            path: shown.clone(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        for (field, kind, is_kind) in REQUIRED {
            if !is_kind(&summary[field]) {
                return Err(MitsubaError::Field {
                    path: shown,
                    field,
                    kind,
                });
            }
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            summary,
        })
    }

    fn num(&self, key: &str) -> Option<f64> {
        self.summary[key].as_f64()
    }

    /// Copies the check's images into `report_dir/mitsuba/` (unless they are already there) and
    /// returns the report's Markdown section.
    pub fn section(&self, report_dir: &Path) -> std::io::Result<String> {
        let target = report_dir.join("mitsuba");
        std::fs::create_dir_all(&target)?;
        let same_dir = match (target.canonicalize(), self.dir.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        };
        let mut shown = Vec::new();
        for (file, caption) in IMAGES {
            let src = self.dir.join(file);
            if !src.is_file() {
                continue;
            }
            if !same_dir {
                write_atomically(&target.join(file), &std::fs::read(&src)?)?;
            }
            shown.push((file, caption));
        }
        let s = &self.summary;
        let pct = |k: &str| {
            self.num(k)
                .map_or("—".into(), |v| format!("{:.2} %", 100.0 * v))
        };
        let sci = |k: &str| self.num(k).map_or("—".into(), |v| format!("{v:.2e}"));
        let int = |k: &str| self.num(k).map_or("—".into(), |v| format!("{v:.0}"));
        let ms = |k: &str| {
            self.num(k)
                .map_or("—".into(), |v| format!("{:.1}", 1e3 * v))
        };
        let verdict = |k: &str| match s[k].as_bool() {
            Some(true) => "PASS",
            Some(false) => "FAIL",
            None => "—",
        };
        let res = |i: usize| {
            s["resolution"]
                .as_array()
                .and_then(|r| r.get(i))
                .and_then(Value::as_u64)
                .unwrap_or(0)
        };
        let (w, h) = (res(0), res(1));
        let mut md = String::new();
        let _ = writeln!(md, "## Against Mitsuba 3\n\n`scripts/mitsuba_check.py` ({}, {w} × {h} px): the same unlit view rendered by Mitsuba; the mirror as {}. Geometry: the object and point Mitsuba's own reflected ray meets through each pixel centre, against catoptric's buffers. Colour: Mitsuba's per-pixel Z-test (Student-t at the Welch–Satterthwaite degrees of freedom), Šidák-corrected at {} over every pixel and channel ({} tests).\n", s["variant"].as_str().unwrap_or("?"), s["mirror"].as_str().unwrap_or("?"), s["colour_alpha"].as_f64().unwrap_or(0.01), 3 * w * h);
        let _ = writeln!(
            md,
            "| check | catoptric reference | catoptric forward |\n|---|---|---|"
        );
        let _ = writeln!(
            md,
            "| same object (mirror pixels) | {} | {} |",
            pct("same_object_fraction"),
            pct("forward_same_object_fraction")
        );
        let _ = writeln!(
            md,
            "| same object and point within {} | {} | — |",
            s["point_tolerance"].as_f64().unwrap_or(0.0),
            pct("same_object_and_point_fraction")
        );
        let _ = writeln!(
            md,
            "| source-point error, median / p99 (reference), median / p95 (forward) | {} / {} | {} / {} |",
            sci("source_point_error_median"),
            sci("source_point_error_p99"),
            sci("forward_source_point_error_median"),
            sci("forward_source_point_error_p95")
        );
        let _ = writeln!(
            md,
            "| colour tests rejected | {} | {} |",
            int("colour_reference_failing_tests"),
            int("colour_forward_failing_tests")
        );
        let _ = writeln!(
            md,
            "| verdict (geometry ≥ 99.9 %, colour: no rejection, lit: nothing unexplained) | {} (geometry {}, colour {}) | pixel-centre sampling: not expected to pass the colour test at edges |",
            verdict("pass"),
            verdict("geometry_pass"),
            verdict("colour_pass")
        );
        if s.get("lit_pass").is_some() {
            let causes = &s["lit_reference_rejected_by_cause"];
            let cause = |k: &str| causes[k].as_u64().map_or("—".into(), |v| v.to_string());
            let _ = writeln!(
                md,
                "\n**Lit view** (the scene's {} light(s), {} with shadows): catoptric's model (ambient 0.1 plus each light's `I cos θ / d²`, shadow rays) evaluated at pixel centres with Mitsuba's intersections, two-sided diffuse BSDF, bitmap textures and `point` / `directional` emitters, against catoptric's lit frames; a pixel is rejected where a channel differs by more than {} × (1 + value).\n",
                int("lit_lights"),
                int("lit_shadowed_lights"),
                s["lit_tolerance"].as_f64().unwrap_or(0.0)
            );
            let _ = writeln!(
                md,
                "| lit view | catoptric reference | catoptric forward |\n|---|---|---|\n| pixels within 0.01 | {} | {} |\n| pixels rejected | {} (object edge {}, shadow edge {}, terminator {}, texture edge {}, unexplained {}) | {} |\n| verdict (nothing unexplained) | {} | interpolated between exact vertices: reported |",
                pct("lit_reference_within_0.01"),
                pct("lit_forward_within_0.01"),
                int("lit_reference_rejected_pixels"),
                cause("object_edge"),
                cause("shadow_edge"),
                cause("terminator"),
                cause("texture_edge"),
                cause("unexplained"),
                int("lit_forward_rejected_pixels"),
                verdict("lit_pass")
            );
        }
        let _ = writeln!(
            md,
            "\nTime per sample per pixel on this view, measured in the same run: Mitsuba {} ms, catoptric's reference {} ms (whole image, every thread).\n",
            ms("mitsuba_s_per_spp"),
            ms("catoptric_wall_s_per_spp")
        );
        for (file, caption) in shown {
            let _ = writeln!(md, "{caption}:\n\n![{caption}](mitsuba/{file})\n");
        }
        Ok(md)
    }
}
