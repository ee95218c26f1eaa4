//! Dump the 1 ms event frames of chosen steps of the default `blurnav demo`
//! flight as float32 `.npy` (per-pixel |p| counts), the realistic input of
//! the perception benchmark:
//!
//!     cd bench/demo_window && cargo run --release -- OUT_DIR 46 92
//!     BLURNAV_PERCEPTION_FRAME=OUT_DIR/step_0046.npy \
//!         cargo bench -p blurnav-focus --bench perception
//!
//! A standalone package (not a workspace member): the perception crate
//! must not depend on the simulator, so this lives outside it.

use blurnav_eval::{BlurnavConfig, Method, StepView, TrialSpec, run_trial};

fn write_npy(path: &std::path::Path, w: usize, h: usize, data: &[u16]) -> std::io::Result<()> {
    let dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({h}, {w}), }}");
    let pad = (64 - (10 + dict.len() + 1) % 64) % 64;
    let header = format!("{dict}{}\n", " ".repeat(pad));
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(header.len() as u16).to_le_bytes());
    b.extend_from_slice(header.as_bytes());
    for &v in data {
        b.extend_from_slice(&f32::from(v).to_le_bytes());
    }
    std::fs::write(path, b)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(args.next().ok_or("usage: demo_window OUT_DIR STEP...")?);
    let wanted: Vec<usize> = args.map(|a| a.parse()).collect::<Result<_, _>>()?;
    let last = *wanted.iter().max().ok_or("name at least one step")?;
    std::fs::create_dir_all(&out)?;
    let config = BlurnavConfig::default();
    let spec = TrialSpec::from_config(&config)?;
    let mut observer = |v: &StepView<'_>| {
        let r = v.record;
        if let (true, Some(f)) = (wanted.contains(&r.step), v.snapshot.event_frame) {
            let active = f.data.iter().filter(|&&c| c > 0).count();
            println!(
                "step {} t {:.2} s at {:?}: {} events, {:.2} % of pixels fired, target yaw {:.3} rad",
                r.step,
                r.time_s,
                r.position_m,
                r.events_in_window,
                100.0 * active as f64 / f.data.len() as f64,
                r.command.target_yaw_rad
            );
            let path = out.join(format!("step_{:04}.npy", r.step));
            if let Err(e) = write_npy(&path, f.width, f.height, &f.data) {
                eprintln!("{}: {e}", path.display());
            }
            if r.step == last {
                std::process::exit(0);
            }
        }
        Ok(())
    };
    run_trial(&config, Method::Defocus, &spec, &mut observer)?;
    Ok(())
}
