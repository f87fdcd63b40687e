//! The stability suite's claims (f64): no NaN or infinity in any family; the exact solvers keep
//! the single true solution to the family's limit within 1e-12 of the mirror size; the fast path's
//! measured band (it stops at grazing incidence n̂·û_c ≤ 1e-9 on the sphere).

use catoptric::stability::run;

#[test]
fn every_family_is_stable_in_f64_outside_the_measured_bands() {
    let (rows, summaries) = run();
    assert!(summaries.len() >= 11 * 8);
    for s in summaries.iter().filter(|s| s.precision == "f64") {
        assert_eq!(s.non_finite, 0, "{s:?}");
        assert!(s.max_error <= 1e-12, "{s:?}");
        if s.solver != "fast" {
            assert!(s.first_failure.is_none(), "{s:?}");
        }
    }
    let fast_grazing = summaries
        .iter()
        .find(|s| {
            s.solver == "fast" && s.precision == "f64" && s.family == "grazing incidence (sphere)"
        })
        .unwrap();
    assert_eq!(fast_grazing.first_failure, Some(1e-9));
    // Residuals: at the rounding floor 64 ε |X| / distance, ≤ 1e-12 rad wherever P and c are
    // farther than 1e-3 from R.
    for r in rows.iter().filter(|r| r.precision == "f64" && r.ok) {
        let near = r.family.starts_with("point near the surface") && r.parameter < 1e-3;
        if !near {
            assert!(r.law_residual_rad <= 1e-12, "{r:?}");
        }
    }
}

#[test]
fn the_stability_page_names_only_files_it_wrote() {
    let (rows, summaries) = run();
    let dir = tempfile::tempdir().unwrap();
    let index = catoptric::report::stability_page::write(dir.path(), &rows, &summaries).unwrap();
    let html = std::fs::read_to_string(index).unwrap();
    let mut n = 0;
    for part in html.split("src=\"").skip(1) {
        let src = &part[..part.find('"').unwrap()];
        assert!(dir.path().join(src).is_file(), "missing {src}");
        n += 1;
    }
    assert_eq!(n, 11);
}
