//! The `catoptric` command line: a thin layer over library calls ([`cli`]).

mod cli;

use clap::Parser;
use cli::args::Command;
use cli::CliError;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "catoptric",
    version,
    about = "Accurate reflections in quadric mirrors, and how accurate they are.",
    after_help = "Exit codes: 0 done; 1 an I/O or internal failure; 2 bad input (a scene file, asset, CSV or argument): nothing was written and no existing file changed. Every command estimates its peak memory first and refuses work above --max-memory (1 GiB by default)."
)]
struct Cli {
    /// Without a subcommand: `report` on the shipped default scene (scenes/toy_room.toml).
    #[command(subcommand)]
    command: Option<Command>,
    /// Memory budget (GiB): a command whose estimated peak memory is above it is refused
    /// before any work (exit code 2).
    #[arg(long, global = true, value_name = "GIB", default_value_t = 1.0, value_parser = cli::args::parse_gib)]
    max_memory: f64,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    catoptric::limits::set_budget((cli.max_memory * (1u64 << 30) as f64) as u64);
    // Without a subcommand: `report` with its defaults (clap's, written once).
    let command = cli.command.unwrap_or_else(|| {
        Cli::parse_from(["catoptric", "report"])
            .command
            .expect("report parses")
    });
    let result = match command {
        Command::Project(args) => cli::project(args),
        Command::Report(args) => cli::report(args),
        Command::Check { scene, json } => cli::check(&scene, json),
        Command::Render(args) => cli::render(args),
        Command::View(args) => cli::view(args),
        Command::Sweep(args) => cli::sweep(args),
        Command::Stability { out, json } => cli::stability(&out, json),
        Command::Export {
            what:
                cli::args::ExportWhat::Mitsuba {
                    scene,
                    out,
                    spp,
                    lit,
                },
        } => cli::export_mitsuba(
            &scene,
            &out,
            spp,
            if lit {
                catoptric::export::View::Lit
            } else {
                catoptric::export::View::Unlit
            },
        ),
        Command::Bench {
            what:
                cli::args::BenchWhat::Solvers {
                    json,
                    points,
                    repeats,
                    seed,
                    only,
                    device,
                },
        } => cli::bench_solvers_cmd(
            json,
            points,
            repeats,
            seed,
            &only,
            cli::args::device_of(device),
        ),
        Command::Bench {
            what:
                cli::args::BenchWhat::Forward {
                    scenes,
                    width,
                    height,
                    vertices,
                    targets,
                    levels,
                    frames,
                    outputs,
                    device,
                    json,
                },
        } => cli::bench_forward_cmd(
            &scenes,
            (width, height),
            &cli::args::forward_settings(&vertices, &levels, &targets),
            frames,
            outputs.outputs(),
            cli::args::device_of(device),
            json,
        ),
        Command::Bench {
            what:
                cli::args::BenchWhat::Reference {
                    scenes,
                    width,
                    height,
                    repeats,
                    json,
                },
        } => cli::bench_reference_cmd(&scenes, width, height, repeats, json),
    };
    // Beside the estimates it printed: what the run held at its peak.
    if std::env::var_os("CATOPTRIC_PRINT_ESTIMATE").is_some() {
        if let Some(peak) = catoptric::limits::peak_resident_bytes() {
            eprintln!("catoptric: peak resident {peak} bytes");
        }
    }
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError::Input(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
        Err(CliError::Failure(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
