#!/usr/bin/env python3
"""The soak: posecastd for a long time (30 minutes by default) the way an operator runs it.

500 wandering Fox (../shared/assets/Fox.glb with tests/graphs/fox.graph.toml) and 50 viewers
over TCP, UDP and WebSocket that connect and disconnect at random, a controller creating and
destroying entities and setting parameters, hostile traffic (all of it soak_load), a SIGHUP
every 30 s (the config alternately adds and removes one entity), and every 5 minutes a kill -9
and a restart from --state-dir on the same ports. It reports, over time and in total:
  - the daemon's resident memory and open file descriptors (they should stay flat): per life,
    the least-squares slope after a warm-up, in kB per entity per minute, and a verdict against
    --rss-slope-limit / --fd-slope-limit (--fail-if-not-flat makes it fail the run),
  - tick duration p99 (the daemon's window) and overruns, frames dropped for slow clients,
  - restarts survived (the daemon back with every entity restored and its graph state, the
    viewers back on their own), reloads applied,
  - state lost: what the state directory held at each kill against the controller's ledger;
    nothing older than the write interval (plus a slack) may be missing.

  tests/soak/soak.py [--build DIR] [--seconds 1800] [--out FILE.json] [--smoke] ...
  (cmake --build build --target posecastd soak_load first)

--smoke is the ctest: 10 s, 100 Fox, 12 viewers, SIGHUP every 2.5 s, one kill -9 at 6 s. It
checks the machinery (no crash, restarts survived, no state lost, every reload applied, no
sanitizer report), not the figures. Exit status: 0 pass, 1 fail, 77 skipped (Fox.glb missing
and CI unset). Python 3 standard library only.
"""

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
TOKEN = "soak-token"
SANITIZER = re.compile(r"ERROR: (AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer)|"
                       r"runtime error: |SUMMARY: (AddressSanitizer|UndefinedBehaviorSanitizer)")


def log(message):
    print(f"soak: {message}", file=sys.stderr, flush=True)


def loadavg():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def write_atomically(path, text):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def config_text(args, fox, graph, extra):
    lines = [f'controller_token = "{TOKEN}"', f'state_interval = "{args.state_interval}s"',
             "tick_rate = 60", "[limits]", "max_entities = 1024",
             f"max_clients = {args.viewers + 64}",
             "[rigs.fox]", f'path = "{fox}"', "[graphs.fox]", f'path = "{graph}"', 'rig = "fox"']
    for i in range(args.entities):
        # A grid 300 units apart (the Fox is about 79 tall); wander gives each its own speeds.
        lines += ["[[entities]]", f'id = "fox{i:05d}"', 'graph = "fox"',
                  f"position = [{(i % 64) * 300}, 0, {(i // 64) * 300}]", "wander = true",
                  f"seed = {i + 1}"]
    if extra:
        lines += ["[[entities]]", 'id = "hup_extra"', 'graph = "fox"', "position = [0, 0, -600]",
                  "wander = true"]
    return "\n".join(lines) + "\n"


class Daemon:
    """One posecastd at a time; restarts reuse the first life's ports."""

    def __init__(self, args, work, config):
        self.args, self.work, self.config = args, work, config
        self.state = os.path.join(work, "state")
        self.ports = {"listen": 0, "metrics": 0, "http": 0}
        self.proc, self.life, self.log_path = None, 0, None

    def start(self):
        self.life += 1
        self.log_path = os.path.join(self.work, f"daemon{self.life}.log")
        for attempt in range(20):
            p = self.ports
            cmd = [self.args.posecastd, "--listen", f"127.0.0.1:{p['listen']}",
                   "--metrics", f"127.0.0.1:{p['metrics']}", "--http", f"127.0.0.1:{p['http']}",
                   "--state-dir", self.state, "--config", self.config]
            with open(self.log_path, "w") as out:
                self.proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
            deadline = time.monotonic() + self.args.start_timeout
            while time.monotonic() < deadline and self.proc.poll() is None:
                text = self.text()
                if "info config tick_rate_hz=" in text and "http on " in text:
                    break
                time.sleep(0.05)
            text = self.text()
            if self.proc.poll() is None and "http on " in text:
                if not p["listen"]:
                    p["listen"] = int(re.search(r"listening on 127\.0\.0\.1:(\d+)", text).group(1))
                    p["metrics"] = int(re.search(r"metrics on http://127\.0\.0\.1:(\d+)", text).group(1))
                    p["http"] = int(re.search(r"http on 127\.0\.0\.1:(\d+)", text).group(1))
                return True
            # A port of the previous life briefly taken by someone else: try again.
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait()
            log(f"life {self.life}: start attempt {attempt + 1} failed:\n{text[-2000:]}")
            time.sleep(0.5)
        return False

    def text(self):
        with open(self.log_path, errors="replace") as f:
            return f.read()

    def metrics(self):
        try:
            url = f"http://127.0.0.1:{self.ports['metrics']}/metrics"
            with urllib.request.urlopen(url, timeout=3) as r:
                body = r.read().decode()
        except OSError:
            return None
        values = {}
        for line in body.splitlines():
            if line and not line.startswith("#"):
                name, _, value = line.rpartition(" ")
                try:
                    values[name] = float(value)
                except ValueError:
                    pass
        return values

    def rss_kb_and_fds(self):
        try:
            with open(f"/proc/{self.proc.pid}/status") as f:
                rss = int(re.search(r"VmRSS:\s+(\d+)", f.read()).group(1))
            fds = len(os.listdir(f"/proc/{self.proc.pid}/fd"))
            return rss, fds
        except (OSError, AttributeError):
            return None, None


def read_ledger(path):
    ops = []
    try:
        with open(path) as f:
            for line in f:
                if line.endswith("\n"):
                    ops.append(json.loads(line))
    except FileNotFoundError:
        pass
    return ops


def check_state(state_path, ops, kill_ns, slack_ns, config_names, earlier_kills_ns=()):
    """What the next start will read, against the ledger: (problems, checked names).

    An operation within the slack before an earlier kill may have died with that daemon; when
    nothing touched the name since, its outcome is still open and the name is not checked."""
    try:
        with open(state_path) as f:
            state = json.load(f)
    except (OSError, ValueError) as e:
        return [f"state file unreadable or torn: {e}"], 0, None
    present = {e["name"]: e for e in state.get("entities", [])}
    problems = [f"config entity {n} missing from the state" for n in config_names if n not in present]
    history = {}
    for op in ops:
        if op["t_ns"] <= kill_ns:
            history.setdefault(op["name"], []).append(op)
    checked = 0
    for name, events in history.items():
        settled = [o for o in events if o["t_ns"] <= kill_ns - slack_ns]
        if not settled or len(settled) != len(events):
            continue  # nothing old enough, or something within the interval: either may show
        last = settled[-1]
        if not last["ok"]:
            continue  # a request that timed out (a kill) may or may not have been applied
        if any(k - slack_ns < last["t_ns"] <= k for k in earlier_kills_ns):
            continue  # it may have died with an earlier daemon, and nothing touched it since
        checked += 1
        if last["op"] == "destroy":
            if name in present:
                problems.append(f"{name} destroyed {(kill_ns - last['t_ns']) / 1e9:.1f} s before the kill is back")
        elif name not in present:
            problems.append(f"{name} ({last['op']} {(kill_ns - last['t_ns']) / 1e9:.1f} s before the kill) lost")
        elif last["op"] == "set":
            speed = present[name].get("params", {}).get("speed")
            if speed is None or abs(speed - last["value"]) > 1e-3:
                problems.append(f"{name}: speed {speed}, set to {last['value']} "
                                f"{(kill_ns - last['t_ns']) / 1e9:.1f} s before the kill")
    return problems, checked, state


def slope_per_minute(points):
    """Least-squares slope of (seconds, value) points, per minute."""
    if len(points) < 3:
        return 0.0
    xs = [p[0] for p in points]
    ys = [p[1] for p in points]
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    den = sum((x - mx) ** 2 for x in xs)
    return 0.0 if den == 0 else 60.0 * sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / den


def least_squares(rows, ys):
    """Coefficients c minimising |rows c - ys| (normal equations), or None when singular."""
    n = len(rows[0])
    m = [[sum(r[i] * r[j] for r in rows) for j in range(n)] + [sum(r[i] * y for r, y in zip(rows, ys))]
         for i in range(n)]
    for c in range(n):
        pivot = max(range(c, n), key=lambda r: abs(m[r][c]))
        m[c], m[pivot] = m[pivot], m[c]
        if abs(m[c][c]) < 1e-9:
            return None
        for r in range(n):
            if r != c:
                f = m[r][c] / m[c][c]
                m[r] = [a - f * b for a, b in zip(m[r], m[c])]
    return [m[i][n] / m[i][i] for i in range(n)]


def life_figures(samples, args):
    """Per life: memory and descriptors, and whether they stay flat after the warm-up.

    Resident memory follows how many entities and viewers there are (a viewer holds its buffers
    while connected), and both drift at random in the soak; what must not rise is the rest: the
    slope in time of RSS fitted jointly on time, entities and viewers, per entity."""
    per_life = []
    for life in sorted({s["life"] for s in samples}):
        ss = [s for s in samples if s["life"] == life and s["rss_kb"] is not None]
        if not ss:
            continue
        t0 = ss[0]["t"]
        warm = [s for s in ss if s["t"] - t0 >= args.warmup] or ss
        counts = [s["entities"] for s in warm if s.get("entities")]
        entities = statistics.fmean(counts) if counts else args.entities
        rss_slope = slope_per_minute([(s["t"], s["rss_kb"]) for s in warm])
        fd_slope = slope_per_minute([(s["t"], s["fds"]) for s in warm])
        fit = [s for s in warm if s.get("entities") is not None and s.get("clients") is not None]
        coef = None
        if len(fit) >= 8:
            coef = least_squares([[1.0, s["t"] / 60.0, s["entities"], s["clients"]] for s in fit],
                                 [s["rss_kb"] for s in fit])
        time_slope = coef[1] if coef else rss_slope  # kB/min the counts do not explain
        per_entity_slope = time_slope / max(1.0, entities)
        # A verdict needs a minute of samples after the warm-up; shorter lives are only shown.
        judged = warm[-1]["t"] - warm[0]["t"] >= 60 and len(warm) >= 5
        flat = per_entity_slope <= args.rss_slope_limit and fd_slope <= args.fd_slope_limit
        per_life.append({
            "life": life, "seconds": round(ss[-1]["t"] - t0, 1),
            "rss_kb_first": warm[0]["rss_kb"], "rss_kb_last": warm[-1]["rss_kb"],
            "rss_kb_min_after_warmup": min(s["rss_kb"] for s in warm),
            "rss_kb_max": max(s["rss_kb"] for s in ss),
            "entities_mean": round(entities, 1),
            "rss_kb_per_entity_mean": round(statistics.fmean(s["rss_kb"] for s in warm) / max(1.0, entities), 1),
            "rss_kb_per_min_after_warmup": round(rss_slope, 1),
            "rss_kb_per_min_beyond_counts": round(time_slope, 1),
            "rss_kb_per_entity_fitted": round(coef[2], 1) if coef else None,
            "rss_kb_per_viewer_fitted": round(coef[3], 1) if coef else None,
            "rss_kb_per_entity_per_min": round(per_entity_slope, 3),
            "fds_min": min(s["fds"] for s in ss), "fds_max": max(s["fds"] for s in ss),
            "fds_last": ss[-1]["fds"],
            "fds_per_min_after_warmup": round(fd_slope, 2),
            "flat": (flat if judged else None)})
    return per_life


def log_verdicts(per_life, args):
    for life in per_life:
        verdict = {True: "flat", False: "NOT FLAT", None: "too short to judge"}[life["flat"]]
        log(f"life {life['life']}: {verdict}: resident memory {life['rss_kb_per_entity_per_min']:+.3f} "
            f"kB/entity/min beyond the entity and viewer counts (limit {args.rss_slope_limit}; "
            f"{life['rss_kb_per_min_beyond_counts']:+.0f} kB/min, plain slope "
            f"{life['rss_kb_per_min_after_warmup']:+.0f} kB/min; {life['rss_kb_per_entity_mean']} kB "
            f"per entity at {life['entities_mean']:.0f} entities, {life['rss_kb_min_after_warmup']}-"
            f"{life['rss_kb_max']} kB), descriptors {life['fds_per_min_after_warmup']:+.2f}/min "
            f"(limit {args.fd_slope_limit})")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--build", default=os.path.join(REPO, "build"))
    p.add_argument("--posecastd")
    p.add_argument("--load")
    p.add_argument("--shared", default=os.environ.get("POSECAST_SHARED_DIR", os.path.join(REPO, "..", "shared")))
    p.add_argument("--seconds", type=float, default=1800)
    p.add_argument("--entities", type=int, default=500)
    p.add_argument("--viewers", type=int, default=50)
    p.add_argument("--sighup-every", type=float, default=30)
    p.add_argument("--kill-every", type=float, default=300)
    p.add_argument("--state-interval", type=float, default=1.0)
    p.add_argument("--slack", type=float, default=2.0,
                   help="seconds beyond the state interval a write may take (more under ASan)")
    p.add_argument("--sample-every", type=float, default=5.0)
    p.add_argument("--warmup", type=float, default=60, help="seconds of each life left out of the slopes")
    p.add_argument("--rss-slope-limit", type=float, default=0.5,
                   help="kB per entity per minute: a life whose resident memory grows faster after "
                        "the warm-up, beyond what its entity and viewer counts explain, is not flat")
    p.add_argument("--fd-slope-limit", type=float, default=2.0,
                   help="open descriptors per minute: a life whose count grows faster is not flat")
    p.add_argument("--fail-if-not-flat", action="store_true",
                   help="a life that is not flat fails the run (it is reported either way)")
    p.add_argument("--start-timeout", type=float, default=60)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out")
    p.add_argument("--smoke", action="store_true")
    p.add_argument("--analyse", metavar="FILE.json",
                   help="only print the per-life figures and verdicts of an earlier run's --out")
    args = p.parse_args()
    if args.analyse:
        with open(args.analyse) as f:
            per_life = life_figures(json.load(f)["samples"], args)
        for life in per_life:
            log("life " + json.dumps(life))
        log_verdicts(per_life, args)
        return 1 if any(l["flat"] is False for l in per_life) else 0
    explicit = {a.split("=")[0] for a in sys.argv[1:] if a.startswith("--")}
    if args.smoke:
        smoke = {"seconds": 10, "entities": 100, "viewers": 12, "sighup_every": 2.5,
                 "kill_every": 6, "sample_every": 0.5, "warmup": 1}
        for key, value in smoke.items():
            if "--" + key.replace("_", "-") not in explicit:
                setattr(args, key, value)
    args.posecastd = args.posecastd or os.path.join(args.build, "server", "posecastd")
    args.load = args.load or os.path.join(args.build, "tests", "soak", "soak_load")
    fox = os.path.abspath(os.path.join(args.shared, "assets", "Fox.glb"))
    graph = os.path.join(REPO, "tests", "graphs", "fox.graph.toml")
    for f in (args.posecastd, args.load):
        if not os.access(f, os.X_OK):
            log(f"{f} not built (cmake --build build --target posecastd soak_load)")
            return 1
    if not os.path.isfile(fox):
        if os.environ.get("CI"):
            log(f"{fox} missing under CI")
            return 1
        log(f"skipped: {fox} missing (set POSECAST_SHARED_DIR or --shared)")
        return 77

    work = tempfile.mkdtemp(prefix="posecast-soak.")
    config = os.path.join(work, "soak.toml")
    extra = False
    write_atomically(config, config_text(args, fox, graph, extra))
    config_names = [f"fox{i:05d}" for i in range(args.entities)]
    slack_ns = int((args.state_interval + args.slack) * 1e9)  # the interval plus a write
    report = {"command": " ".join(sys.argv), "cores": os.cpu_count(), "loadavg_start": loadavg(),
              "seconds": args.seconds, "entities": args.entities, "viewers": args.viewers,
              "sighup_every_s": args.sighup_every, "kill_every_s": args.kill_every,
              "state_interval_s": args.state_interval, "samples": [], "kills": [], "lives": []}
    failures = []
    daemon = Daemon(args, work, config)
    log(f"work dir {work}; load {loadavg()}")
    if not daemon.start():
        log("the daemon did not start")
        return 1
    ledger = os.path.join(work, "ledger.jsonl")
    load_cmd = [args.load, "--port", str(daemon.ports["listen"]), "--http-port", str(daemon.ports["http"]),
                "--metrics-port", str(daemon.ports["metrics"]), "--token", TOKEN, "--ledger", ledger,
                "--seconds", str(args.seconds + 600), "--viewers", str(args.viewers),
                "--fox-entities", str(args.entities), "--seed", str(args.seed)]
    load_out = open(os.path.join(work, "load.json"), "w")
    load_err = open(os.path.join(work, "load.log"), "w")
    load = subprocess.Popen(load_cmd, stdout=load_out, stderr=load_err)
    start = time.monotonic()
    next_sample, next_hup, next_kill = start, start + args.sighup_every, start + args.kill_every
    reloads_sent = reloads_ok = restarts = restarts_ok = 0
    kills_ns = []  # when each earlier kill -9 landed (monotonic ns)
    life_start, life_metrics = start, None
    lives = []

    def end_life(how):
        lives.append({"life": daemon.life, "ended": how, "seconds": time.monotonic() - life_start,
                      "last_metrics": life_metrics})

    while time.monotonic() - start < args.seconds:
        now = time.monotonic()
        if daemon.proc.poll() is not None:
            failures.append(f"life {daemon.life}: the daemon exited on its own "
                            f"(status {daemon.proc.returncode})")
            end_life("crashed")
            break
        if load.poll() is not None:
            failures.append(f"soak_load exited early (status {load.returncode})")
            break
        if now >= next_sample:
            next_sample += args.sample_every
            rss, fds = daemon.rss_kb_and_fds()
            m = daemon.metrics()
            if m is not None:
                life_metrics = m
            sample = {"t": round(now - start, 2), "life": daemon.life, "rss_kb": rss, "fds": fds}
            if m is not None:
                sample.update({
                    "tick_p99_ms": round(m.get('posecast_tick_duration_seconds{quantile="0.99"}', 0) * 1e3, 3),
                    "tick_max_ms": round(m.get('posecast_tick_duration_seconds{quantile="1"}', 0) * 1e3, 3),
                    "wire_p99_ms": round(m.get('posecast_tick_to_wire_seconds{quantile="0.99"}', 0) * 1e3, 3),
                    "overruns": m.get("posecast_tick_overruns_total"),
                    "skipped": m.get("posecast_ticks_skipped_total"),
                    "frames_sent": m.get("posecast_frames_sent_total"),
                    "frames_dropped": m.get("posecast_frames_dropped_total"),
                    "clients": m.get("posecast_clients"), "entities": m.get("posecast_entities")})
            report["samples"].append(sample)
            if len(report["samples"]) % max(1, int(60 / args.sample_every)) == 0:
                log(f"t={sample['t']:.0f}s life {daemon.life} rss {rss} kB fds {fds} "
                    f"p99 {sample.get('tick_p99_ms')} ms clients {sample.get('clients')} "
                    f"entities {sample.get('entities')} load {loadavg()}")
        if now >= next_hup:
            next_hup += args.sighup_every
            extra = not extra
            write_atomically(config, config_text(args, fox, graph, extra))
            before = daemon.text().count("info reload status=ok")
            daemon.proc.send_signal(signal.SIGHUP)
            reloads_sent += 1
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline and daemon.text().count("info reload status=ok") == before:
                time.sleep(0.05)
            if daemon.text().count("info reload status=ok") > before:
                reloads_ok += 1
            else:
                failures.append(f"life {daemon.life}: SIGHUP {reloads_sent} was not applied")
        if now >= next_kill:
            next_kill += args.kill_every
            kill_ns = time.monotonic_ns()
            daemon.proc.send_signal(signal.SIGKILL)
            daemon.proc.wait()
            end_life("kill -9")
            restarts += 1
            torn_tmp = os.path.exists(os.path.join(daemon.state, "state.json.tmp"))
            problems, checked, state = check_state(os.path.join(daemon.state, "state.json"),
                                                   read_ledger(ledger), kill_ns, slack_ns, config_names,
                                                   kills_ns)
            kills_ns.append(kill_ns)
            kill = {"t": round(time.monotonic() - start, 2), "life": daemon.life,
                    "write_in_progress": torn_tmp, "ledger_names_checked": checked,
                    "state_lost": problems[:20], "state_lost_count": len(problems),
                    "entities_in_state": len(state["entities"]) if state else None}
            if problems:
                failures.append(f"kill {restarts}: {len(problems)} state problems: {problems[:3]}")
            if not daemon.start():
                failures.append(f"restart {restarts} failed")
                report["kills"].append(kill)
                break
            life_start, life_metrics = time.monotonic(), None
            text = daemon.text()
            restored = text.count("info entity_restored id=")
            fresh = text.count(" graph_state=restored")
            kill.update({"restored": restored, "graph_state_restored": fresh,
                         "state_read_error": "state_read" in text})
            expected = kill["entities_in_state"]
            if "state_read" in text or restored != expected or fresh != expected:
                failures.append(f"restart {restarts}: {restored} restored ({fresh} with graph state) "
                                f"of {expected}; state_read error: {'state_read' in text}")
            else:
                restarts_ok += 1
            report["kills"].append(kill)
            log(f"kill -9 #{restarts} at t={kill['t']:.0f}s: {expected} entities in the state, "
                f"{restored} restored, {checked} ledger names checked, {len(problems)} lost, "
                f"write in progress: {torn_tmp}")
        time.sleep(0.05)

    # End: the load first (its counts), then the daemon with SIGTERM (its tick statistics).
    load.send_signal(signal.SIGTERM)
    try:
        load.wait(timeout=60)
    except subprocess.TimeoutExpired:
        load.kill()
        load.wait()
        failures.append("soak_load did not stop on SIGTERM")
    load_out.close()
    load_err.close()
    try:
        with open(os.path.join(work, "load.json")) as f:
            report["load"] = json.loads(f.read().strip().splitlines()[-1])
    except (OSError, ValueError, IndexError):
        failures.append("soak_load printed no summary")
    with open(os.path.join(work, "load.log"), errors="replace") as f:
        load_log = f.read()
    if SANITIZER.search(load_log):
        failures.append("sanitizer report from soak_load:\n" + load_log[-3000:])
    if daemon.proc.poll() is None:
        daemon.proc.send_signal(signal.SIGTERM)
        try:
            status = daemon.proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            daemon.proc.kill()
            status = daemon.proc.wait()
            failures.append("posecastd did not exit on SIGTERM")
        if status != 0:
            failures.append(f"posecastd exited with status {status} after SIGTERM")
        end_life("SIGTERM")
        stats = re.findall(r"tick statistics: (.*)", daemon.text())
        report["final_tick_statistics"] = stats[-1] if stats else None
    for life in range(1, daemon.life + 1):
        with open(os.path.join(work, f"daemon{life}.log"), errors="replace") as f:
            text = f.read()
        if SANITIZER.search(text):
            failures.append(f"sanitizer report from posecastd (life {life}):\n{text[-3000:]}")

    # Figures.
    report["loadavg_end"] = loadavg()
    report["lives"] = lives
    samples = report["samples"]
    per_life = life_figures(samples, args)
    p99s = [s["tick_p99_ms"] for s in samples if s.get("tick_p99_ms")]
    dropped = sum((l["last_metrics"] or {}).get("posecast_frames_dropped_total", 0) for l in lives)
    sent = sum((l["last_metrics"] or {}).get("posecast_frames_sent_total", 0) for l in lives)
    overruns = sum((l["last_metrics"] or {}).get("posecast_tick_overruns_total", 0) for l in lives)
    skipped = sum((l["last_metrics"] or {}).get("posecast_ticks_skipped_total", 0) for l in lives)
    report["summary"] = {
        "per_life": per_life,
        "tick_p99_ms_median": round(statistics.median(p99s), 3) if p99s else None,
        "tick_p99_ms_max": max(p99s) if p99s else None,
        "overruns": overruns, "ticks_skipped": skipped,
        "frames_sent": sent, "frames_dropped": dropped,
        "frames_dropped_share": round(dropped / sent, 6) if sent else None,
        "reloads": f"{reloads_ok}/{reloads_sent}", "restarts_survived": f"{restarts_ok}/{restarts}",
        "state_lost": sum(k["state_lost_count"] for k in report["kills"]),
        "kills_during_a_write": sum(1 for k in report["kills"] if k["write_in_progress"]),
        "ledger_names_checked": sum(k["ledger_names_checked"] for k in report["kills"]),
        "flat": all(l["flat"] is not False for l in per_life) if per_life else None,
        "failures": failures}
    not_flat = [l["life"] for l in per_life if l["flat"] is False]
    if not_flat and args.fail_if_not_flat:
        failures.append(f"resident memory or descriptors not flat in lives {not_flat}")
    if report["kills"] and report["summary"]["ledger_names_checked"] == 0:
        failures.append("no ledger entry was old enough at any kill: the state check saw nothing")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(report, f, indent=1)
    summary = dict(report["summary"])
    summary.pop("per_life")
    log("summary " + json.dumps(summary))
    for life in per_life:
        log("life " + json.dumps(life))
    log_verdicts(per_life, args)
    log(f"load average {report['loadavg_start']} -> {report['loadavg_end']}")
    if "load" in report:
        log("load " + json.dumps(report["load"]))
    if not failures:
        import shutil
        shutil.rmtree(work, ignore_errors=True)
    else:
        log(f"FAILED (logs kept in {work}):")
        for f in failures:
            log("  " + f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
