//! Development probe: runs the detector on 16-bit PNG depth frames and prints a summary line per
//! frame; with `--labels DIR`, writes a false-colour label PNG per frame for inspection.
//! (The product's command is `exograsp detect`; this stays dependency-free of the I/O crate.)
#![allow(clippy::unwrap_used)] // A development probe: a panic is its error report.

use std::time::Instant;

use exograsp_core::{Clock, DepthImage, DetectConfig, Detector, Intrinsics};

/// The wall clock of this dependency-free probe (the product's is `exograsp_io::clock::WallClock`).
struct Wall(Instant);
impl Clock for Wall {
    fn now_ns(&self) -> u64 {
        self.0.elapsed().as_nanos() as u64
    }
    fn sleep(&mut self, d: std::time::Duration) {
        std::thread::sleep(d);
    }
}

fn load(path: &str, unit: f64) -> DepthImage {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    let data: Vec<u16> = buf[..info.buffer_size()]
        .chunks_exact(2)
        .map(|c| u16::from_be_bytes([c[0], c[1]]))
        .collect();
    DepthImage::new(info.width, info.height, unit, data).unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // probe fx fy cx cy unit_m [--labels DIR] [--set k=v ...] FILES...
    let f: Vec<f64> = args[..5].iter().map(|a| a.parse().unwrap()).collect();
    let mut rest = &args[5..];
    let mut labels_dir = None;
    let mut toml = String::new();
    loop {
        match rest.first().map(String::as_str) {
            Some("--labels") => {
                labels_dir = Some(rest[1].clone());
                rest = &rest[2..];
            }
            Some("--toml") => {
                toml.push_str(&rest[1].replace(';', "\n"));
                toml.push('\n');
                rest = &rest[2..];
            }
            _ => break,
        }
    }
    let cfg = DetectConfig::from_toml_str(&toml).unwrap();
    let mut det = Detector::new(cfg).unwrap();
    let mut clock = Wall(Instant::now());
    for path in rest {
        let depth = load(path, f[4]);
        let intr = Intrinsics {
            width: depth.width,
            height: depth.height,
            fx: f[0],
            fy: f[1],
            cx: f[2],
            cy: f[3],
        };
        // Fastest of `PROBE_REPS` runs (default 5), per stage: robust on a shared machine.
        let reps: usize = std::env::var("PROBE_REPS").map_or(5, |r| r.parse().unwrap());
        let mut best = f64::INFINITY;
        let mut d = None;
        let mut fastest = [f64::INFINITY; 6];
        for _ in 0..reps {
            let r = det.detect(&depth, &intr, &mut clock).unwrap();
            best = best.min(r.timing_ms.total);
            let t = &r.timing_ms;
            for (f, v) in fastest
                .iter_mut()
                .zip([t.cloud, t.density, t.prosac, t.residual, t.dbscan, t.scene])
            {
                *f = f.min(v);
            }
            d = Some(r);
        }
        let mut d = d.unwrap();
        let t = &mut d.timing_ms;
        [t.cloud, t.density, t.prosac, t.residual, t.dbscan, t.scene] = fastest;
        t.total = best;
        let name = std::path::Path::new(path)
            .file_name()
            .unwrap()
            .to_string_lossy()
            .to_string();
        println!(
            "{name}: {:?} N={} plane={:?} clusters={} target={:?} best_ms={best:.2} t={:?}",
            d.status,
            d.points,
            d.plane.map(|p| (
                p.plane.normal.map(|v| (v * 1000.0).round() / 1000.0),
                p.plane.d_mm.round(),
                p.inliers,
                p.iterations
            )),
            d.clusters.len(),
            d.target.map(|t| (t.id, t.centroid_mm.map(|v| v.round()))),
            d.timing_ms
        );
        if std::env::var("PROBE_BEND").is_ok() {
            let s = det.support_surface();
            let (peak, recovered) = s.last_fit();
            println!(
                "  bend: applied {} peak {peak:.1} mm, recovered {:.0} % of the band's misses, q {:?}",
                s.is_active(),
                100.0 * recovered,
                s.coefficients().map(|v| (v * 10.0).round() / 10.0)
            );
        }
        if std::env::var("PROBE_CANDIDATES").is_ok() {
            let (c, k) = det.plane_candidates();
            for (i, c) in c.iter().enumerate() {
                println!(
                    "  {} n={:?} d={:.0} inl={} it={} up={:.2} stand={} rise={:.0} cen={:?}",
                    if i == k { "*" } else { " " },
                    c.fit.plane.normal.map(|v| (v * 1000.0).round() / 1000.0),
                    c.fit.plane.d_mm,
                    c.fit.inliers,
                    c.fit.iterations,
                    c.up_cos,
                    c.standing,
                    c.rise_mm,
                    c.centroid_mm.map(|v| v.round())
                );
            }
        }
        if let Some(dir) = &labels_dir {
            let mut lab = Vec::new();
            det.label_image(&depth, &mut lab);
            let pal = |l: u16| -> [u8; 3] {
                match l {
                    0 => [0, 0, 0],
                    1 => [90, 90, 90],
                    2 => [255, 255, 255],
                    k => {
                        let h = (k as u32).wrapping_mul(2654435761);
                        [
                            (h >> 8) as u8 | 64,
                            (h >> 16) as u8 | 64,
                            (h >> 24) as u8 | 64,
                        ]
                    }
                }
            };
            let mut rgb = Vec::with_capacity(lab.len() * 3);
            for (i, &l) in lab.iter().enumerate() {
                let mut c = pal(l);
                if let Some(t) = d.target {
                    if l == 3 + t.id as u16
                        && (i / depth.width as usize + i % depth.width as usize) % 6 < 3
                    {
                        c = [255, 0, 0];
                    }
                }
                rgb.extend_from_slice(&c);
            }
            let out = format!("{dir}/{name}");
            let file = std::fs::File::create(&out).unwrap();
            let mut enc =
                png::Encoder::new(std::io::BufWriter::new(file), depth.width, depth.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.write_header().unwrap().write_image_data(&rgb).unwrap();
        }
    }
}
