//! `blurnav config`: print the default configuration or check a file.

use std::path::PathBuf;

use anyhow::Context;
use blurnav_eval::BlurnavConfig;

/// Arguments.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("action").required(true).args(["print_defaults", "check"])))]
pub struct Args {
    /// Print the full default configuration as TOML (every section, every field).
    #[arg(long)]
    pub print_defaults: bool,
    /// Parse and validate a configuration file; the error names the field.
    #[arg(long, value_name = "FILE")]
    pub check: Option<PathBuf>,
}

/// Run the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.print_defaults {
        let text = BlurnavConfig::default()
            .to_toml_string()
            .context("writing the default configuration")?;
        use std::io::Write;
        std::io::stdout().write_all(text.as_bytes())?;
    }
    if let Some(path) = args.check {
        BlurnavConfig::load(&path)?;
        println!("{}: ok", path.display());
    }
    Ok(())
}
