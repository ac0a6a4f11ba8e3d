//! The `straightedge` command: a thin layer over the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::{Parser, Subcommand};

use straightedge::report::{paper::experiment_text, write_atomic};
use straightedge::synth::paper;

/// Kinematic calibration of six-axis robots from a ruled straight edge.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the main job on the embedded default data (for now: the paper's
    /// simulated experiment).
    ///
    /// Example: straightedge demo
    Demo {
        /// Also write the full result as JSON.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
    /// Simulated experiments.
    Simulate {
        #[command(subcommand)]
        what: Simulate,
    },
}

#[derive(Subcommand)]
enum Simulate {
    /// The paper's experiment (Section 8, Tables 1–3), and what lies beyond.
    ///
    /// Example: straightedge simulate paper --json paper.json
    Paper {
        /// Also write the full result as JSON.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
}

fn simulate_paper(json: Option<PathBuf>) -> anyhow::Result<()> {
    let experiment = paper::run_experiment().context("the paper experiment failed")?;
    print!("{}", experiment_text(&experiment));
    if let Some(path) = json {
        let text = serde_json::to_string_pretty(&experiment)?;
        write_atomic(&path, text.as_bytes())?;
        println!("\nwrote {}", path.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    let result = match cli.command {
        Command::Demo { json } => simulate_paper(json),
        Command::Simulate {
            what: Simulate::Paper { json },
        } => simulate_paper(json),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
