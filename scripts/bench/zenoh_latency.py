#!/usr/bin/env python3
"""Frame → host → glove-node command latency of the distributed system on loopback.

Four processes: `exograsp virtual-mcu`, `exograsp node glove --latency` on it, `exograsp node camera`
playing the fixture .bag in a loop at FPS, and the host `exograsp run --source zenoh… --actuator
zenoh…`. The glove node measures, for every new frame a command answers, camera publication → command
received (one clock: loopback). CPU per frame of each process from /proc/PID/stat, peak and final RSS
of the host from /proc/PID/status, frames published / received / handed on from the nodes' summaries.

    python3 scripts/bench/zenoh_latency.py EXOGRASP_BINARY --fps 10 30 90 --seconds 20 [--no-shm]

Prints one JSON object per rate.
"""

import argparse
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
BAG = os.path.join(ROOT, "fixtures", "recordings", "uois_lab_tabletop_9frames.bag")
TICK = os.sysconf("SC_CLK_TCK")


def port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def cpu_s(pid):
    with open("/proc/%d/stat" % pid) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def rss_kb(pid):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def last_json(text):
    for line in reversed(text.splitlines()):
        line = line.strip()
        if line.startswith("{"):
            try:
                return json.loads(line)
            except ValueError:
                pass
    return {}


def one(exe, fps, seconds, shm):
    shm_flag = [] if shm else ["--no-shm"]
    shm_opt = "" if shm else "&shm=off"
    mcu = subprocess.Popen([exe, "virtual-mcu"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    pty = mcu.stdout.readline().strip()
    gp, cp = port(), port()
    glove = subprocess.Popen(
        [exe, "node", "glove", "--actuator", "serial:" + pty, "--listen", "tcp/127.0.0.1:%d" % gp, "--latency"]
        + shm_flag, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    cam = subprocess.Popen(
        [exe, "node", "camera", "--source", "bag:" + BAG, "--loop", "--fps", str(fps), "--listen",
         "tcp/127.0.0.1:%d" % cp, "--wait-subscriber", "--start-delay-s", "1", "--duration-s", str(seconds + 3)]
        + shm_flag, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    host = subprocess.Popen(
        [exe, "run", "--source", "zenoh?connect=tcp/127.0.0.1:%d&timeout_ms=30000%s" % (cp, shm_opt),
         "--actuator", "zenoh?connect=tcp/127.0.0.1:%d&timeout_ms=30000%s" % (gp, shm_opt),
         "--arm", "--duration-s", str(seconds), "--quiet", "--stats-every", "1000"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    rss = []
    cpu = {}
    while host.poll() is None:
        try:
            rss.append(rss_kb(host.pid))
            cpu = {"host": cpu_s(host.pid), "camera": cpu_s(cam.pid), "glove": cpu_s(glove.pid)}
        except OSError:
            pass
        time.sleep(0.5)
    host_out, host_err = host.communicate()
    cam_out, cam_err = cam.communicate(timeout=60)
    glove.send_signal(signal.SIGTERM)
    glove_out, glove_err = glove.communicate(timeout=30)
    mcu.kill()
    mcu.wait()
    c = last_json(cam_out)
    g = last_json(glove_out)
    received = re.search(r"(\d+) frame messages received, (\d+) overwritten", host_err)
    camera_line = re.search(r"camera: (\d+) frames handed on, (\d+) duplicates dropped, (\d+) missing", host_out + host_err)
    frames = max(c.get("frames", 0), 1)
    return {
        "fps": fps,
        "transport": "shm" if shm else "tcp",
        "seconds": seconds,
        "published": c.get("frames"),
        "received_by_host": int(received.group(1)) if received else None,
        "overwritten_before_taken": int(received.group(2)) if received else None,
        "handed_to_loop": int(camera_line.group(1)) if camera_line else None,
        "frame_to_glove_node_ms": g.get("frame_to_node_ms"),
        "cpu_ms_per_frame": {k: round(v * 1e3 / frames, 3) for k, v in cpu.items()},
        "camera_encode_ms_per_frame": c.get("encode_ms_per_frame"),
        "camera_bytes_per_frame": c.get("bytes_per_frame"),
        "host_rss_kb": {"first": rss[2] if len(rss) > 2 else None, "max": max(rss) if rss else None,
                        "last": rss[-1] if rss else None},
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("exe")
    ap.add_argument("--fps", type=float, nargs="+", default=[10, 30, 90])
    ap.add_argument("--seconds", type=float, default=20)
    ap.add_argument("--no-shm", action="store_true")
    a = ap.parse_args()
    for fps in a.fps:
        print(json.dumps(one(a.exe, fps, a.seconds, not a.no_shm)), flush=True)


if __name__ == "__main__":
    sys.exit(main())
