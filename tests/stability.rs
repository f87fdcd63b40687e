//! The stability suite's claims, pinned to the bands measured (docs/measurements.md, "Stability suite"): no NaN or
//! infinity anywhere; the exact solvers keep every true solution to each convex family's limit;
//! the concave bands (fold, ring) where they are; the ring reported as a ring; the condition
//! estimate tracking the observed error; the f32 strategy within its bound.

use catoptric::stability::{run, Results, Summary, F32_CHECKED_MAX_ERROR};
use std::sync::OnceLock;

fn results() -> &'static Results {
    static R: OnceLock<Results> = OnceLock::new();
    R.get_or_init(run)
}

fn summary(family_prefix: &str, solver: &str, precision: &str) -> &'static Summary {
    results()
        .summaries
        .iter()
        .find(|s| {
            s.family.starts_with(family_prefix) && s.solver == solver && s.precision == precision
        })
        .unwrap_or_else(|| panic!("no summary for {family_prefix} / {solver} / {precision}"))
}

const CONCAVE: [&str; 2] = ["fold of a concave sphere", "ring breaking"];
const SNAPPED: &str = "c on the axis, R → the vertex";

#[test]
fn f64_is_finite_everywhere_and_exact_on_every_convex_family() {
    let r = results();
    assert!(r.summaries.len() >= 18 * 4 * 3, "{}", r.summaries.len());
    for s in r.summaries.iter() {
        assert_eq!(s.non_finite, 0, "{s:?}");
    }
    for s in r.summaries.iter().filter(|s| s.precision == "f64") {
        if CONCAVE.iter().any(|c| s.family.starts_with(c)) {
            continue;
        }
        if s.family.starts_with(SNAPPED) {
            // Inside the classification band (c on the axis, P within 1e-10 of it) the answer is
            // the degenerate vertex, off by the distance to the axis — which the estimate adds.
            assert!(s.max_error <= 1.1e-10, "{s:?}");
        } else {
            assert!(s.max_error <= 1e-12, "{s:?}");
        }
        if s.solver != "fast" {
            assert!(s.failed_at.is_empty(), "{s:?}");
        }
    }
    // The fast path's band: it stops at grazing incidence n̂·û_c ≤ 1e-9 (the exact solvers
    // take over in the renderers' own fallbacks only when it reports no convergence).
    let fast = summary("grazing incidence (sphere)", "fast", "f64");
    assert_eq!(fast.first_failure, Some(1e-9), "{fast:?}");
    let fast = summary("point at infinity, grazing", "fast", "f64");
    assert_eq!(fast.first_failure, Some(1e-9), "{fast:?}");
}

#[test]
fn law_residual_is_at_the_rounding_floor_outside_the_near_surface_band() {
    // ≤ 1e-12 rad wherever P and c are farther than 1e-3 from R (the floor is 64 ε |X| / distance).
    for r in results()
        .rows
        .iter()
        .filter(|r| r.precision == "f64" && r.ok && r.expected > 0)
    {
        let near = (r.family.starts_with("point near the surface")
            || r.family.starts_with("camera near the surface"))
            && r.parameter < 1e-3;
        if r.snapped {
            // Inside the classification band (c and P within 1e-10 relative of an axis) the degenerate
            // answer stands for R: its residual is the angle the snap costs, and the prediction
            // covers the error.
            assert!(r.predicted_error >= r.error, "{r:?}");
        } else if !near && r.law_residual_rad.is_finite() {
            assert!(r.law_residual_rad <= 1e-12, "{r:?}");
        }
    }
}

#[test]
fn the_concave_bands_are_where_they_were_measured() {
    // Fold: the polynomial and reference solvers resolve the merging pair down to δ = 1e-6
    // (pair 1.8e-6 apart); closer pairs are reported as one (deduplication at 1e-7, a double
    // root being determined only to √ε ≈ 1e-8 in f64). The curve search misses the partner
    // from δ = 1e-3 (pair 1.8e-3 apart; its close-pair test resolves δ = 1e-2).
    for solver in ["polynomial", "reference"] {
        let s = summary("fold of a concave sphere", solver, "f64");
        assert_eq!(s.first_failure, Some(1e-7), "{s:?}");
    }
    let s = summary("fold of a concave sphere", "quadric-intersection", "f64");
    assert_eq!(s.first_failure, Some(1e-3), "{s:?}");
    // Ring breaking: at δ = 0 every solver reports the ring; the polynomial solver keeps the
    // four points down to δ = 1e-12 (their azimuth is determined only to ε/δ; at 1e-9 the
    // condition estimate flags it, and the error stays below the flag); the reference (grid
    // minima and valley seeds) misses the off-axis pair from 1e-7 (from 1e-3 with grid minima
    // alone).
    for solver in ["quadric-intersection", "polynomial", "reference", "fast"] {
        let ring = results()
            .rows
            .iter()
            .find(|r| {
                r.family.starts_with("ring breaking")
                    && r.parameter == 0.0
                    && r.solver == solver
                    && r.precision == "f64"
            })
            .unwrap();
        assert_eq!(ring.ring_found, Some(true), "{ring:?}");
        assert!(ring.ok, "{ring:?}");
    }
    let s = summary("ring breaking", "polynomial", "f64");
    assert!(s.failed_at.is_empty(), "{s:?}");
    let flagged = results()
        .rows
        .iter()
        .find(|r| {
            r.family.starts_with("ring breaking")
                && r.parameter == 1e-9
                && r.solver == "polynomial"
                && r.precision == "f64"
        })
        .unwrap();
    assert!(flagged.predicted_error >= flagged.error, "{flagged:?}");
    let s = summary("ring breaking", "reference", "f64");
    assert_eq!(s.first_failure, Some(1e-7), "{s:?}");
}

#[test]
fn the_condition_estimate_tracks_the_observed_error() {
    for t in &results().tracking {
        assert!(t.rows >= 200, "{t:?}");
        // Observed errors are at most the prediction in ≥ 95 % of rows, and at most 10^2.1 above
        // it anywhere (f64: the fast path near grazing incidence; f32: P 1e-6 from the sphere).
        assert!(t.within_prediction >= 0.95, "{t:?}");
        assert!(t.log10_ratio_max <= 2.1, "{t:?}");
        // A pessimistic but informative estimate: the median ratio is within a decade.
        assert!(
            t.log10_ratio_median > -1.0 && t.log10_ratio_median <= 0.0,
            "{t:?}"
        );
        // The correlation of log errors: f64 0.54, f32 0.56 (0.66 and 0.65 with the older root
        // isolation by derivatives, which ended on a worse rounding of the concave sphere's
        // ring-breaking roots: now their errors are far below the estimate, which stays put).
        assert!(t.correlation >= 0.5, "{t:?}");
    }
}

#[test]
fn the_f32_strategy_stays_within_its_bound() {
    // f32 with the condition-guided f64 fallback: wherever pure f32 fails on a convex family,
    // the strategy still returns the true point within its bound (the fast path's own f64 band
    // aside).
    for s in results()
        .summaries
        .iter()
        .filter(|s| s.precision == "f32→f64" && !CONCAVE.iter().any(|c| s.family.starts_with(c)))
    {
        assert!(s.max_error <= F32_CHECKED_MAX_ERROR, "{s:?}");
        let f64_twin = summary(&s.family, &s.solver, "f64");
        assert_eq!(s.failed_at, f64_twin.failed_at, "{s:?}");
    }
    // Pure f32 does fail (e.g. no solution from grazing 1e-8 on the sphere), so the fallback is
    // what makes the difference.
    let pure = summary("grazing incidence (sphere)", "polynomial", "f32");
    assert_eq!(pure.first_failure, Some(1e-8), "{pure:?}");
}

#[test]
fn the_stability_page_names_only_files_it_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let index = catoptric::report::stability_page::write(dir.path(), results()).unwrap();
    let html = std::fs::read_to_string(index).unwrap();
    let mut n = 0;
    for part in html.split("src=\"").skip(1) {
        let src = &part[..part.find('"').unwrap()];
        assert!(dir.path().join(src).is_file(), "missing {src}");
        n += 1;
    }
    assert_eq!(n, 18);
    assert!(html.contains("How the condition estimate tracks the observed error"));
}
