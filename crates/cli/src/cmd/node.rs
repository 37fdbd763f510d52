//! `exograsp node camera|glove|codecs` (feature `zenoh`): the processes of the distributed
//! system (crates/net).
//!
//! - `node camera --source SPEC`: plays any `--source` on its schedule and publishes every
//!   frame (`KEYEXPR`, default `exograsp/camera/depth`, plus the ROS 2 `Image` and `CameraInfo`
//!   topics); the host reads it with `--source zenoh[:KEYEXPR]?connect=…`. At the end it prints
//!   one JSON line: frames, bytes and encode time per frame.
//! - `node glove --actuator serial:PORT`: owns the board's serial port; `exograsp run
//!   --actuator zenoh[:KEYEXPR]?connect=…` drives it; the glove is released when the host goes
//!   away.
//! - `node codecs --source SPEC`: bytes and CPU time per frame of each lossless codec on a
//!   source's frames (how `--codec`'s default was chosen).
//!
//! The nodes run until their source ends, `--duration-s` is over, or SIGINT / SIGTERM.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use exograsp_net::codec::Codec;
use exograsp_net::NetConfig;
use exograsp_runtime::source::{SimSpec, SourceSpec};

/// The subcommands.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Publish a depth source's frames over Zenoh (and as ROS 2 topics).
    Camera(CameraArgs),
    /// Own the glove board's serial port; take servo commands from the host over Zenoh.
    Glove(GloveArgs),
    /// Measure the lossless depth codecs on a source's frames.
    Codecs(CodecsArgs),
}

/// How a node joins the network.
#[derive(clap::Args, Clone)]
pub struct NetArgs {
    /// Connect to this endpoint (tcp/HOST:PORT); repeatable.
    #[arg(long)]
    pub connect: Vec<String>,
    /// Listen on this endpoint (tcp/HOST:PORT); repeatable.
    #[arg(long)]
    pub listen: Vec<String>,
    /// Find peers by multicast scouting (off: only the endpoints given).
    #[arg(long)]
    pub scouting: bool,
    /// No shared memory with peers on this machine.
    #[arg(long)]
    pub no_shm: bool,
    /// ROS 2 domain id of the ROS topics.
    #[arg(long, default_value_t = 0)]
    pub domain: u32,
    /// ROS 2 namespace of the ROS topics.
    #[arg(long, default_value = "/exograsp")]
    pub namespace: String,
    /// Publish no ROS 2 topics or graph tokens.
    #[arg(long)]
    pub no_ros: bool,
    /// Stop after this many seconds.
    #[arg(long)]
    pub duration_s: Option<f64>,
}

impl NetArgs {
    fn config(&self) -> anyhow::Result<NetConfig> {
        let mut c = NetConfig::default();
        for e in &self.connect {
            c.set("connect", e).map_err(|e| anyhow::anyhow!("--{e}"))?;
        }
        for e in &self.listen {
            c.set("listen", e).map_err(|e| anyhow::anyhow!("--{e}"))?;
        }
        c.scouting = self.scouting;
        c.shm = !self.no_shm;
        c.ros = !self.no_ros;
        c.set("domain", &self.domain.to_string())
            .map_err(|e| anyhow::anyhow!("--{e}"))?;
        c.set("namespace", &self.namespace)
            .map_err(|e| anyhow::anyhow!("--{e}"))?;
        c.validate().map_err(|e| {
            anyhow::anyhow!(
                "{}",
                e.to_string()
                    .replace(
                        "connect=ENDPOINT or listen=ENDPOINT",
                        "--connect or --listen"
                    )
                    .replace(" (--connect / --listen on nodes)", "")
                    .replace("turn scouting on", "--scouting")
            )
        })?;
        exograsp_runtime::check_positive("--duration-s", self.duration_s)?;
        Ok(c)
    }
}

/// `node camera`.
#[derive(clap::Args)]
pub struct CameraArgs {
    /// The depth source (the `--source` grammar of `run`: `bag:FILE`, `dir:PATH`, `sim:approach…`, `realsense…`).
    #[arg(long)]
    pub source: String,
    /// Playback rate, frames per second (default: the source's own).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Key expression of the frames.
    #[arg(long, default_value = exograsp_runtime::source::DEFAULT_ZENOH_CAMERA_KEY)]
    pub key: String,
    /// Lossless codec of the frames: rvl, png or raw.
    #[arg(long, default_value = "rvl")]
    pub codec: String,
    /// Play the source again each time it ends.
    #[arg(long = "loop")]
    pub loop_source: bool,
    /// Wait this long before the first frame, s (subscribers joining).
    #[arg(long, default_value_t = 0.5)]
    pub start_delay_s: f64,
    /// Before the first frame, wait (up to 60 s) until a subscriber matches the frames or the
    /// ROS 2 image topic; then `--start-delay-s` more.
    #[arg(long)]
    pub wait_subscriber: bool,
    /// The network.
    #[command(flatten)]
    pub net: NetArgs,
}

/// `node glove`.
#[derive(clap::Args)]
pub struct GloveArgs {
    /// The board: `serial:PORT`.
    #[arg(long)]
    pub actuator: String,
    /// Key expression of the glove's topics.
    #[arg(long, default_value = exograsp_runtime::actuator::DEFAULT_ZENOH_GLOVE_KEY)]
    pub key: String,
    /// Print the frame → node latencies (p50, p99) in the summary line: the camera node's clock
    /// against this node's (across machines, only as good as their synchronisation; negative
    /// ones are counted apart).
    #[arg(long)]
    pub latency: bool,
    /// The network.
    #[command(flatten)]
    pub net: NetArgs,
}

/// `node codecs`.
#[derive(clap::Args)]
pub struct CodecsArgs {
    /// The depth source.
    #[arg(long)]
    pub source: String,
    /// Frames to measure (from the start).
    #[arg(long, default_value_t = 100)]
    pub frames: usize,
}

fn stop_flag() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = Arc::clone(&stop);
    ctrlc::set_handler(move || s.store(true, Ordering::SeqCst))
        .map_err(|e| anyhow::anyhow!("installing the signal handler: {e}"))?;
    Ok(stop)
}

/// Runs the subcommand.
pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Camera(a) => camera(a),
        Command::Glove(a) => glove(a),
        Command::Codecs(a) => codecs(a),
    }
}

fn camera(a: CameraArgs) -> anyhow::Result<ExitCode> {
    let config = a.net.config()?;
    let codec: Codec = a.codec.parse().map_err(anyhow::Error::msg)?;
    exograsp_runtime::check_positive("--fps", a.fps)?;
    let spec = SourceSpec::parse(&a.source, &SimSpec::default())?;
    let mut feed = if a.loop_source {
        spec.open_feed_looping(a.fps)?
    } else {
        spec.open_feed(a.fps)?
    };
    let nominal = a.fps.unwrap_or(0.0);
    let mut publisher =
        exograsp_net::camera::CameraPublisher::open(&config, &a.key, codec, nominal)?;
    eprintln!(
        "camera node: {} → {} ({}, codec {}, session {})",
        spec.describe(),
        a.key,
        config.describe(),
        codec.name(),
        publisher.zid()
    );
    let stop = stop_flag()?;
    if a.wait_subscriber && !publisher.wait_for_subscriber(Duration::from_secs(60))? {
        anyhow::bail!(
            "--wait-subscriber: no subscriber of {} within 60 s ({})",
            a.key,
            config.describe()
        );
    }
    std::thread::sleep(Duration::from_secs_f64(a.start_delay_s.max(0.0)));
    let start = Instant::now();
    let deadline = a.net.duration_s.map(|s| start + Duration::from_secs_f64(s));
    let (mut frames, mut bytes, mut encode_s, mut put_s) = (0u64, 0u64, 0.0, 0.0);
    let mut late = 0u64;
    while !stop.load(Ordering::SeqCst) && deadline.is_none_or(|d| Instant::now() < d) {
        let Some(f) = feed.next_frame()? else { break };
        let due = start + Duration::from_secs_f64(f.due_s.max(0.0));
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        } else if now - due > Duration::from_millis(5) {
            late += 1;
        }
        let cost = publisher.publish(&f.frame)?;
        frames += 1;
        bytes += cost.bytes as u64;
        encode_s += cost.encode_s;
        put_s += cost.put_s;
    }
    if !stop.load(Ordering::SeqCst) && deadline.is_none_or(|d| Instant::now() < d) {
        publisher.end(frames)?;
        // Give the message time to leave before the session closes.
        std::thread::sleep(Duration::from_millis(200));
    }
    let n = frames.max(1) as f64;
    println!(
        "{}",
        serde_json::json!({
            "node": "camera",
            "frames": frames,
            "late_frames": late,
            "codec": codec.name(),
            "bytes_per_frame": bytes as f64 / n,
            "encode_ms_per_frame": encode_s * 1e3 / n,
            "put_ms_per_frame": put_s * 1e3 / n,
            "wall_s": start.elapsed().as_secs_f64(),
        })
    );
    Ok(ExitCode::SUCCESS)
}

fn glove(a: GloveArgs) -> anyhow::Result<ExitCode> {
    let config = a.net.config()?;
    let port = a
        .actuator
        .strip_prefix("serial:")
        .filter(|p| !p.is_empty())
        .ok_or_else(|| {
            anyhow::anyhow!(
                "--actuator: the glove node owns a board: expected serial:PORT, got `{}`",
                a.actuator
            )
        })?;
    let stop = stop_flag()?;
    if let Some(s) = a.net.duration_s {
        let st = Arc::clone(&stop);
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_secs_f64(s));
            st.store(true, Ordering::SeqCst);
        });
    }
    let report = exograsp_net::glove_node::run_glove_node(port, &a.key, &config, &stop, |l| {
        eprintln!("{l}")
    })?;
    let lat = &report.frame_to_node_ms;
    let mut out = serde_json::json!({
        "node": "glove",
        "commands": report.commands,
        "malformed": report.malformed,
        "host_losses": report.host_losses,
        "rate_limited": report.rate_limited,
    });
    if a.latency {
        out["frame_to_node_ms"] = serde_json::json!({
            "n": lat.len(),
            "p50": lat.quantile(0.5),
            "p99": lat.quantile(0.99),
            "negative": report.negative_latencies,
        });
    }
    println!("{out}");
    Ok(ExitCode::SUCCESS)
}

fn codecs(a: CodecsArgs) -> anyhow::Result<ExitCode> {
    let spec = SourceSpec::parse(&a.source, &SimSpec::default())?;
    let mut src = spec.open(None)?;
    let mut frames = Vec::new();
    while frames.len() < a.frames {
        match src.next_frame()? {
            Some(f) => frames.push(f),
            None => break,
        }
    }
    anyhow::ensure!(!frames.is_empty(), "--source {}: no frames", a.source);
    for codec in Codec::ALL {
        let (mut bytes, mut enc, mut dec) = (0usize, Vec::new(), Vec::new());
        for f in &frames {
            let d = &f.depth;
            let t = Instant::now();
            let e = codec.encode(d.width, d.height, &d.data)?;
            enc.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            let back = codec.decode(&e, d.data.len())?;
            dec.push(t.elapsed().as_secs_f64() * 1e3);
            anyhow::ensure!(
                back == d.data,
                "{}: not lossless on {}",
                codec.name(),
                f.origin
            );
            bytes += e.len();
        }
        let raw = frames.iter().map(|f| f.depth.data.len() * 2).sum::<usize>();
        println!(
            "{}",
            serde_json::json!({
                "codec": codec.name(),
                "frames": frames.len(),
                "bytes_per_frame": bytes as f64 / frames.len() as f64,
                "ratio": raw as f64 / bytes as f64,
                "encode_ms_median": exograsp_core::quantiles::percentile(&enc, 0.5),
                "decode_ms_median": exograsp_core::quantiles::percentile(&dec, 0.5),
            })
        );
    }
    Ok(ExitCode::SUCCESS)
}
