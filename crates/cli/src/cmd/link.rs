//! `exograsp link`: talk to the glove's microcontroller (a board on a serial port, or
//! `exograsp virtual-mcu`).

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use exograsp_link::{GloveLink, LinkConfig};
use exograsp_protocol::{board_id, faults, flags, Status, PROTOCOL_VERSION};

use super::args::Format;

/// Subcommands.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Handshake, versions, a status readout and the round-trip latency.
    Probe(ProbeArgs),
}

/// Arguments of `link probe`.
#[derive(clap::Args)]
pub struct ProbeArgs {
    /// Serial port of the board (e.g. /dev/ttyACM0, or the path `virtual-mcu` printed).
    pub port: String,
    /// Number of status round trips to time.
    #[arg(long, default_value_t = 20)]
    pub count: u32,
    /// Baud rate.
    #[arg(long, default_value_t = 115_200)]
    pub baud: u32,
    /// Reply timeout per attempt, in milliseconds.
    #[arg(long, default_value_t = 200)]
    pub timeout_ms: u64,
    /// What to print on stdout: the readable readout, or one JSON object.
    #[arg(long, value_enum, default_value_t = Format::Text, value_name = "FORMAT")]
    pub format: Format,
}

/// Runs the subcommand.
pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Probe(args) => probe(&args),
    }
}

fn board_name(id: u8) -> &'static str {
    match id {
        board_id::VIRTUAL => "virtual (firmware core on a pty)",
        board_id::ESP32C3 => "ESP32-C3",
        board_id::ARDUINO_UNO => "Arduino Uno",
        _ => "unknown",
    }
}

/// Names of the set [`flags`] bits.
pub fn flag_names(s: &Status) -> Vec<&'static str> {
    [
        (flags::CONNECTED, "connected"),
        (flags::ARMED, "armed"),
        (flags::RELEASING, "releasing"),
        (flags::OPEN, "open"),
        (flags::GRASP_BUTTON, "grasp-button"),
        (flags::RELEASE_BUTTON, "release-button"),
        (flags::FSR_CONTACT, "fsr-contact"),
        (flags::AT_CLOSE_LIMIT, "at-close-limit"),
    ]
    .into_iter()
    .filter(|(bit, _)| s.has_flag(*bit))
    .map(|(_, name)| name)
    .collect()
}

/// Names of the set [`faults`] bits.
pub fn fault_names(s: &Status) -> Vec<&'static str> {
    [
        (faults::HEARTBEAT_LOST, "heartbeat-lost"),
        (faults::FSR_OPEN, "fsr-open"),
        (faults::FSR_SHORT, "fsr-short"),
        (faults::ESTOP, "estop"),
    ]
    .into_iter()
    .filter(|(bit, _)| s.has_fault(*bit))
    .map(|(_, name)| name)
    .collect()
}

fn probe(args: &ProbeArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(args.count >= 1, "--count must be at least 1");
    let config = LinkConfig {
        baud_rate: args.baud,
        reply_timeout: Duration::from_millis(args.timeout_ms),
        reconnect: false,
        ..LinkConfig::default()
    };
    let link =
        GloveLink::open(&args.port, config).with_context(|| format!("probing {}", args.port))?;
    let hello = link.board();
    let mut rtt_ms = Vec::with_capacity(args.count as usize);
    let mut status = link.query_status().context("reading the status")?;
    for _ in 0..args.count {
        let t0 = Instant::now();
        status = link.query_status().context("timing a status round trip")?;
        rtt_ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    rtt_ms.sort_by(f64::total_cmp);
    // Nearest rank, as every percentile (exograsp_core::quantiles): one of the round trips.
    let median = exograsp_core::quantiles::percentile_sorted(&rtt_ms, 0.5).unwrap_or(f64::NAN);
    let (min, max) = (rtt_ms[0], rtt_ms[rtt_ms.len() - 1]);
    let fw = hello.firmware_version;
    let c = status.counters;
    if args.format == Format::Json {
        let out = serde_json::json!({
            "port": args.port,
            "protocol_version": hello.protocol_version,
            "host_protocol_version": PROTOCOL_VERSION,
            "firmware_version": format!("{}.{}.{}", fw[0], fw[1], fw[2]),
            "board_id": hello.board_id,
            "board": board_name(hello.board_id),
            "adc_bits": hello.adc_bits,
            "status": {
                "flags": flag_names(&status),
                "faults": fault_names(&status),
                "servo_command": status.servo_command,
                "servo_target": status.servo_target,
                "closure_permille": status.closure_permille,
                "fsr_adc": status.fsr_adc,
                "uptime_ms": status.uptime_ms,
                "counters": {
                    "crc_errors": c.crc_errors,
                    "framing_errors": c.framing_errors,
                    "malformed": c.malformed,
                    "duplicates": c.duplicates,
                    "stale": c.stale,
                    "dropped": c.dropped,
                    "rate_limited": c.rate_limited,
                    "rejected": c.rejected,
                },
            },
            "round_trips": rtt_ms.len(),
            "rtt_ms": { "min": min, "median": median, "max": max },
        });
        println!("{out}");
    } else {
        let list = |v: Vec<&str>| {
            if v.is_empty() {
                "none".to_owned()
            } else {
                v.join(", ")
            }
        };
        println!("port       {}", args.port);
        println!(
            "protocol   {} (host {PROTOCOL_VERSION})",
            hello.protocol_version
        );
        println!("firmware   {}.{}.{}", fw[0], fw[1], fw[2]);
        println!(
            "board      {} (ADC {}-bit)",
            board_name(hello.board_id),
            hello.adc_bits
        );
        println!("state      {}", list(flag_names(&status)));
        println!("faults     {}", list(fault_names(&status)));
        println!(
            "servo      {} in force (target {}), closure {:.1} %",
            status.servo_command,
            status.servo_target,
            f64::from(status.closure_permille) / 10.0
        );
        println!("fsr        {} ADC", status.fsr_adc);
        println!(
            "counters   crc {}, framing {}, malformed {}, duplicates {}, stale {}, dropped {}, rate-limited {}, rejected {}",
            c.crc_errors, c.framing_errors, c.malformed, c.duplicates, c.stale, c.dropped, c.rate_limited, c.rejected
        );
        println!(
            "latency    {} round trips: min {min:.3} ms, median {median:.3} ms, max {max:.3} ms",
            rtt_ms.len()
        );
    }
    link.close();
    Ok(ExitCode::SUCCESS)
}
