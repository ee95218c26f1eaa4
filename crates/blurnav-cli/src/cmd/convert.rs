//! `blurnav convert IN OUT [--format F]`: re-encode a recording, streaming.

use std::path::PathBuf;

use anyhow::Context;
use blurnav_core::EventBuffer;
use blurnav_io::{Aedat4Compression, Format};

/// Arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Input recording (format from its content).
    pub input: PathBuf,
    /// Output file (format from `--format`, else from its extension; `.raw` is EVT 3.0).
    pub output: PathBuf,
    /// Output format: aedat4, evt2, evt3, text, csv, npy.
    #[arg(long)]
    pub format: Option<Format>,
    /// Input format, when its content and extension do not tell it.
    #[arg(long)]
    pub input_format: Option<Format>,
    /// AEDAT4 packet compression: none, lz4, lz4-high, zstd, zstd-high.
    #[arg(long, default_value = "lz4", value_parser = parse_compression)]
    pub compression: Aedat4Compression,
    /// Keep only events with t ≥ this, µs.
    #[arg(long)]
    pub from_us: Option<i64>,
    /// Keep only events with t < this, µs.
    #[arg(long)]
    pub to_us: Option<i64>,
}

fn parse_compression(s: &str) -> Result<Aedat4Compression, String> {
    Ok(match s.to_ascii_lowercase().replace('_', "-").as_str() {
        "none" => Aedat4Compression::None,
        "lz4" => Aedat4Compression::Lz4,
        "lz4-high" => Aedat4Compression::Lz4High,
        "zstd" => Aedat4Compression::Zstd,
        "zstd-high" => Aedat4Compression::ZstdHigh,
        _ => {
            return Err(format!(
                "unknown compression {s:?}: none, lz4, lz4-high, zstd, zstd-high"
            ));
        }
    })
}

/// Run the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut reader = blurnav_io::open(&args.input, args.input_format)
        .with_context(|| format!("opening {}", args.input.display()))?;
    if args.from_us.is_some() || args.to_us.is_some() {
        reader.set_time_window(
            args.from_us.unwrap_or(i64::MIN),
            args.to_us.unwrap_or(i64::MAX),
        )?;
    }
    let format = match args.format {
        Some(f) => f,
        None => blurnav_io::format_for_output(&args.output)?,
    };
    let meta = reader.metadata().clone();
    let mut writer = if format == Format::Aedat4 {
        blurnav_io::create_aedat4_writer(&args.output, &meta, args.compression)?
    } else {
        blurnav_io::create_writer(&args.output, Some(format), &meta)?
    };
    let bar = match meta.event_count {
        Some(n) => indicatif::ProgressBar::new(n),
        None => indicatif::ProgressBar::new_spinner(),
    };
    let mut batch = EventBuffer::new();
    let mut n = 0u64;
    while reader.next_batch(&mut batch)? {
        writer.write_batch(&batch)?;
        n += batch.len() as u64;
        bar.set_position(n);
    }
    writer.finish()?;
    bar.finish_and_clear();
    eprintln!(
        "{} events: {} ({}) → {} ({format})",
        n,
        args.input.display(),
        meta.format,
        args.output.display()
    );
    Ok(())
}
