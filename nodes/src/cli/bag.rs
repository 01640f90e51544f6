//! `linematch record`, `linematch play` (the bag_recorder / bag_player nodes, run
//! from beside this executable) and `linematch bag info | recover`.

use std::path::PathBuf;
use std::process::Command;

use anyhow::{bail, Context};
use clap::{Args, Subcommand};

/// Arguments of `record` and `play`: an optional file, then the node's own.
#[derive(Args, Debug)]
pub struct NodeRunArgs {
    /// The bag (record: the output, `-p output:=FILE`; play: the input, `-p bag:=FILE`).
    pub file: Option<PathBuf>,
    /// The node's arguments (`-p NAME:=VALUE`, `--params-file`, `--namespace`, …;
    /// `--help` after `--` lists its parameters).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<String>,
}

#[derive(Subcommand, Debug)]
pub enum BagCommand {
    /// Summarise a bag: topics, types, counts, duration, size, damage.
    Info {
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Rewrite what a truncated or damaged bag holds into a new, valid bag.
    Recover {
        input: PathBuf,
        output: PathBuf,
        /// Chunk compression of the output: none, lz4, zstd.
        #[arg(long, default_value = "zstd")]
        compression: String,
        /// Replace an existing output file.
        #[arg(long)]
        force: bool,
    },
}

/// Runs node executable `exec` (beside `linematch`) with `param` set to the file.
pub fn run_node(exec: &str, param: &str, a: NodeRunArgs) -> anyhow::Result<()> {
    let bin = std::env::current_exe()
        .context("locating the executables")?
        .with_file_name(exec);
    if !bin.is_file() {
        bail!(
            "{} not found: build it with `cargo build --release -p linematch-nodes`",
            bin.display()
        );
    }
    let mut c = Command::new(&bin);
    if let Some(f) = &a.file {
        c.arg("-p").arg(format!("{param}:={}", f.display()));
    }
    c.args(&a.args);
    // SIGINT goes to the whole process group: the node closes its bag; we wait for it.
    ctrlc::set_handler(|| {}).context("signal handler")?;
    let status = c
        .status()
        .with_context(|| format!("starting {}", bin.display()))?;
    if !status.success() {
        std::process::exit(status.code().unwrap_or(1));
    }
    Ok(())
}

pub fn run(cmd: BagCommand) -> anyhow::Result<()> {
    match cmd {
        BagCommand::Info { file, json } => {
            let info = bag::BagInfo::read(&file)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&info)?);
            } else {
                print!("{info}");
            }
            Ok(())
        }
        BagCommand::Recover {
            input,
            output,
            compression,
            force,
        } => {
            let c: bag::Compression = compression.parse()?;
            let r = bag::recover(&input, &output, c, force)?;
            match &r.damage {
                Some(d) => println!("{}: {d}", input.display()),
                None => println!("{}: intact", input.display()),
            }
            println!(
                "wrote {} messages on {} topics to {}",
                r.messages,
                r.topics,
                output.display()
            );
            Ok(())
        }
    }
}
