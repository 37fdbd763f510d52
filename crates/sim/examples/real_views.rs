//! What `sim approach --from-real` makes of real captures, for checking by eye:
//!
//! `cargo run --release -p exograsp-sim --example real_views -- DIR OUT [SEQ:FRAME ...]`
//!
//! writes, for every capture of DIR (read as `--from-real DIR` reads it), `OUT/NAME_labels.png`
//! (its labels in the simulator's convention: 1 table, 2 background, 10 + k object k), and for each
//! SEQ:FRAME the ideal depth (before the sensor model, 16-bit PNG, mm) of frame FRAME of grasp
//! sequence SEQ (the set's `--sequences 1` numbering, seed 1, 640×480) as
//! `OUT/seq_SEQ_frame_FRAME_ideal.png`.

use std::path::Path;

use exograsp_sim::real::{
    capture::Capture, load_captures, path::RealConfig, LoadOptions, RealSpec,
};
use exograsp_sim::{d415_intrinsics, SensorModel};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (dir, out) = match (args.get(1), args.get(2)) {
        (Some(d), Some(o)) => (Path::new(d), Path::new(o)),
        _ => return Err("usage: real_views DIR OUT [SEQ:FRAME ...]".into()),
    };
    std::fs::create_dir_all(out)?;
    let inputs = load_captures(dir, &LoadOptions::default())?;
    let captures = inputs
        .iter()
        .enumerate()
        .map(|(i, c)| Capture::build(c, exograsp_sim::frame_seed(1, 21, i as u64)))
        .collect::<Result<Vec<_>, _>>()?;
    for c in &captures {
        let path = out.join(format!("{}_labels.png", c.name));
        exograsp_io::write_label_png(path, c.intrinsics.width, c.intrinsics.height, &c.labels)?;
    }
    let spec = RealSpec {
        targets: RealSpec::every_object(&captures, 1),
        captures,
        config: RealConfig::default(),
        sensor: SensorModel::d415(),
        intrinsics: d415_intrinsics(640, 480)?,
        min_visible_px: 1080,
        seed: 1,
        fingers: Default::default(),
    };
    for which in &args[3..] {
        let (s, f) = which.split_once(':').ok_or("SEQ:FRAME")?;
        let (s, f): (usize, usize) = (s.parse()?, f.parse()?);
        let seq = spec
            .sequence(s)?
            .map_err(|_| format!("no path for sequence {s}"))?;
        let ideal = spec.ideal(&seq, f)?;
        let data: Vec<u16> = ideal
            .depth_m
            .iter()
            .map(|&z| (z * 1000.0).round().min(65535.0) as u16)
            .collect();
        let img = exograsp_core::DepthImage::new(ideal.width, ideal.height, 0.001, data)?;
        let path = out.join(format!("seq_{s}_frame_{f}_ideal.png"));
        exograsp_io::write_depth_png(path, &img, exograsp_io::Overwrite::Allow)?;
    }
    Ok(())
}
