//! `report`: the comparison report of one or more scenes.

use super::args::*;
use super::*;

pub fn report(a: ReportArgs) -> CmdResult {
    use catoptric::report::{run, summary, ReportOptions};
    let input = CliError::Input;
    let scenes = if a.scenes.is_empty() {
        vec![PathBuf::from("scenes/toy_room.toml")]
    } else {
        a.scenes.clone()
    };
    if a.repeats == 0 || a.levels.is_empty() || a.levels.contains(&0) {
        return Err(input(anyhow::anyhow!(
            "--repeats must be positive and --levels a list of positive levels"
        )));
    }
    // Validate every scene before the first measurement.
    let loaded = scenes
        .iter()
        .map(|p| load_scene(p).map_err(|e| input(e.into())))
        .collect::<Result<Vec<_>, _>>()?;
    // Each report goes to OUT/<name>/: two scenes of one name would write one folder.
    for (k, (s, p)) in loaded.iter().zip(&scenes).enumerate() {
        if let Some(q) = loaded[..k].iter().position(|o| o.name == s.name) {
            return Err(input(anyhow::anyhow!(
                "{} and {} are both named \"{}\": their reports would share {}; give one a different `name`",
                scenes[q].display(),
                p.display(),
                s.name,
                a.out.join(&s.name).display()
            )));
        }
    }
    // The output folder must be a folder (or not exist yet), checked before any work.
    if a.out.exists() && !a.out.is_dir() {
        return Err(input(anyhow::anyhow!(
            "--out {} is not a directory",
            a.out.display()
        )));
    }
    for scene in &loaded {
        let mut opts = ReportOptions::new(a.out.join(&scene.name));
        opts.repeats = a.repeats;
        opts.levels = a.levels.clone();
        opts.targets = a.targets.clone();
        opts.error_levels = a.error_levels.clone();
        opts.spp = a.spp;
        opts.cpvv_frames = a.cpvv_frames;
        opts.path_frames = a.path_frames;
        opts.device = device_of(a.device);
        opts.mitsuba = a.mitsuba.as_ref().map(|d| {
            if loaded.len() > 1 || !d.join("summary.json").exists() && d.join(&scene.name).is_dir()
            {
                d.join(&scene.name)
            } else {
                d.clone()
            }
        });
        let bar = indicatif::ProgressBar::new_spinner();
        bar.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {elapsed:>4} {msg}")
                .expect("template"),
        );
        bar.enable_steady_tick(std::time::Duration::from_millis(120));
        let name = scene.name.clone();
        let result = run(scene, &opts, &|step| {
            bar.set_message(format!("{name}: {step}"))
        });
        bar.finish_and_clear();
        let (rep, index) = result.map_err(|e| match e {
            catoptric::report::ReportError::Tessellate(t) => input(t.into()),
            catoptric::report::ReportError::Forward(f) => forward_error(f),
            catoptric::report::ReportError::Mitsuba(m) => input(m.into()),
            catoptric::report::ReportError::OverBudget(m) => input(m.into()),
            other => CliError::Failure(other.into()),
        })?;
        print!("{}", summary(&rep, &index));
    }
    Ok(())
}
