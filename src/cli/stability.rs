//! `stability`: the solvers against the closed-form and double-double catalogue.

use super::*;

pub fn stability(out: &std::path::Path, json: bool) -> CmdResult {
    let results = catoptric::stability::run();
    let summaries = &results.summaries;
    let page = catoptric::report::stability_page::write(out, &results)
        .with_context(|| format!("cannot write {}", out.display()))
        .map_err(CliError::Failure)?;
    if json {
        return print_json(&results);
    }
    println!(
        "{:<52} {:<22} {:<7} {:>10} {:>10} {:>14}",
        "family", "solver", "prec", "max err", "max res", "first failure"
    );
    for s in summaries {
        println!(
            "{:<52} {:<22} {:<7} {:>10.1e} {:>10.1e} {:>14}",
            s.family,
            s.solver,
            s.precision,
            s.max_error,
            s.max_residual_rad,
            s.first_failure
                .map_or("—".to_string(), |v| format!("{v:.0e}"))
        );
    }
    println!("stability page → {}", page.display());
    Ok(())
}
