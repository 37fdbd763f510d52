//! Times the stages of rendering sequences from real captures (the figures of the README's
//! "approach sequences from real captures" section):
//! `cargo run --release -p exograsp-sim --example real_frames -- DIR [FRAMES] [SEED]`
//! loads every capture of DIR, draws one grasp sequence per capture and renders up to FRAMES
//! of its frames (default 40) at 640×480, printing the median time per frame of the splat
//! render, the sensor model, the ground truth and the PNG encoding.

use std::time::Instant;

use exograsp_sim::real::RealSpec;
use exograsp_sim::real::{capture::Capture, load_captures, path::RealConfig, LoadOptions};
use exograsp_sim::{d415_intrinsics, SensorModel};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let dir = args
        .get(1)
        .ok_or("usage: real_frames DIR [FRAMES] [SEED]")?;
    let frames: usize = args.get(2).map_or(Ok(40), |s| s.parse())?;
    let seed: u64 = args.get(3).map_or(Ok(1), |s| s.parse())?;
    let t0 = Instant::now();
    let inputs = load_captures(std::path::Path::new(dir), &LoadOptions::default())?;
    let load_s = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let captures = inputs
        .iter()
        .enumerate()
        .map(|(i, c)| Capture::build(c, i as u64))
        .collect::<Result<Vec<_>, _>>()?;
    let build_s = t0.elapsed().as_secs_f64() / captures.len() as f64;
    let targets = RealSpec::every_object(&captures, 1);
    let spec = RealSpec {
        captures,
        config: RealConfig::default(),
        sensor: SensorModel::d415(),
        intrinsics: d415_intrinsics(640, 480)?,
        min_visible_px: 1080,
        seed,
        targets,
        fingers: Default::default(),
    };
    let (mut draw, mut ideal, mut sensor, mut whole, mut encode) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    if let Ok(dir) = std::env::var("DUMP_LABELS") {
        // DUMP_LABELS=DIR: each capture's labels (the simulator's convention) as a 16-bit PNG.
        for c in &spec.captures {
            let path = std::path::Path::new(&dir).join(format!("{}_labels.png", c.name));
            let (w, h) = (c.intrinsics.width, c.intrinsics.height);
            exograsp_io::write_label_png(path, w, h, &c.labels)?;
        }
        return Ok(());
    }
    if let (Ok(which), Some(out)) = (std::env::var("DUMP_IDEAL"), args.get(4)) {
        // DUMP_IDEAL=SEQ:FRAME: the ideal depth (before the sensor model) of one frame, as a
        // 16-bit PNG in mm, for looking at.
        let (sq, fr) = which.split_once(':').ok_or("DUMP_IDEAL=SEQ:FRAME")?;
        let (sq, fr): (usize, usize) = (sq.parse()?, fr.parse()?);
        let seq = spec.sequence(sq)?.map_err(|_| "no path")?;
        let id = spec.ideal(&seq, fr)?;
        let data: Vec<u16> = id
            .depth_m
            .iter()
            .map(|&z| (z * 1000.0).round().min(65535.0) as u16)
            .collect();
        let img = exograsp_core::DepthImage::new(id.width, id.height, 0.001, data)?;
        exograsp_io::write_depth_png(out, &img, exograsp_io::Overwrite::Allow)?;
        return Ok(());
    }
    for i in 0..spec.targets.len() {
        let t = Instant::now();
        let Ok(seq) = spec.sequence(i)? else { continue };
        draw.push(t.elapsed().as_secs_f64());
        let n = seq.frames();
        for f in (0..n).step_by((n / frames).max(1)) {
            let t = Instant::now();
            let id = spec.ideal(&seq, f)?;
            ideal.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let mut rng = exograsp_core::rng::Rng::new(f as u64);
            let _ = spec.sensor.apply(&id, &spec.intrinsics, &mut rng)?;
            sensor.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let frame = spec.frame(i, &seq, f)?;
            whole.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let _ = exograsp_io::depth::encode_png_depth(&frame.depth)?;
            encode.push(t.elapsed().as_secs_f64());
        }
    }
    let ms = |v: Vec<f64>| median(v) * 1000.0;
    println!(
        "{} captures (load {:.2} s, back-projection {:.0} ms each); {} sequences drawn (median {:.0} ms); \
         per frame median: splat render {:.1} ms, sensor {:.1} ms, whole frame with truth {:.1} ms, \
         PNG {:.1} ms ({} frames)",
        spec.captures.len(),
        load_s,
        build_s * 1000.0,
        draw.len(),
        ms(draw),
        ms(ideal.clone()),
        ms(sensor),
        ms(whole),
        ms(encode),
        ideal.len()
    );
    Ok(())
}
