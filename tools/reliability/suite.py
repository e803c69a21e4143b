#!/usr/bin/env python3
"""MagNav reliability and security suite: runs against a real `magnav serve` on loopback.

  tools/reliability/suite.py --magnav build/magnav [--kills 100] [--seed 1] [--estops 100]
                             [--only cross_site,kill_loop,estop_load]

Cases (each prints a line; the run ends with the plain line `N passed, N failed`):
- cross_site: the safety issue's attacks, as a browser on another page or a rebinding DNS name
  would send them: text/plain and form bodies, a foreign Origin, Origin null, Host of another
  name, the WebSocket upgrade with Host and Origin of the attacker, a bad Sec-WebSocket-Key,
  files outside the dashboard, a scenario named by a path. None may move the robot or release
  an e-stop; a viewer's e-stop must be obeyed.
- kill_loop: SIGKILL the server at seeded random moments while it runs, imports routes and is
  e-stopped; after every restart: the database passes integrity_check, every route version whose
  import was acknowledged (201) is there with its checksum, and a robot e-stopped at the kill
  (acknowledged, not released since) comes back e-stopped.
- stale_sensor: a scenario fault silences the odometry for 6 s of the repeat run; the robot must
  stop with the reason (stop odometry_stale, speed 0) and drive on when it is back.
- estop_load: e-stop latency (request -> 200, the loop has zeroed the command and the latch is
  written: no crash of the server loses it; its fsync follows on the store's thread) while
  import and export loops run; printed p50/p99/max at the client, and from the server's
  /metrics in two parts: to the robot stopped, and to the latch written.

Only loopback addresses are used; every loop is bounded in count and time.
"""
import argparse
import base64
import http.client
import json
import os
import random
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time

RESULTS = []


def check(name, ok, detail=""):
    RESULTS.append(ok)
    print(f"{'ok  ' if ok else 'FAIL'} {name}{(': ' + detail) if detail else ''}", flush=True)
    return ok


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


class Server:
    def __init__(self, magnav, source, db, token="", scenario="small", speed="20"):
        self.magnav, self.source, self.db, self.token = magnav, source, db, token
        self.scenario, self.speed = scenario, speed
        self.port = free_port()
        self.proc = None
        self.log = open(db + ".log", "ab")

    def start(self, timeout_s=30.0):
        env = dict(os.environ)
        if self.token:
            env["MAGNAV_OPERATOR_TOKEN"] = self.token
        self.proc = subprocess.Popen(
            [self.magnav, "serve", "--listen", f"127.0.0.1:{self.port}", "--db", self.db, "--scenario",
             self.scenario, "--speed", self.speed, "--no-auto-teach"],
            cwd=self.source, env=env, stdout=self.log, stderr=self.log)
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if self.proc.poll() is not None:
                raise RuntimeError(f"magnav serve exited with {self.proc.returncode}: see {self.db}.log")
            try:
                if self.request("GET", "/healthz")[0] == 200:
                    return
            except OSError:
                pass
            time.sleep(0.05)  # polling readiness of another process, not synchronising a test
        raise RuntimeError("magnav serve did not come up")

    def kill(self):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait()

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.kill()

    def request(self, method, path, body=None, headers=None, token=True, timeout=15.0):
        h = {}
        if body is not None and not isinstance(body, (bytes, str)):
            body = json.dumps(body)
            h["Content-Type"] = "application/json"
        if method not in ("GET", "HEAD") and "Content-Type" not in h:
            h["Content-Type"] = "application/json"
        if token and self.token:
            h["Authorization"] = f"Bearer {self.token}"
        h.update(headers or {})
        c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)
        try:
            c.putrequest(method, path, skip_host="Host" in h, skip_accept_encoding=True)
            for k, v in h.items():
                c.putheader(k, v)
            data = body.encode() if isinstance(body, str) else body
            if data is not None:
                c.putheader("Content-Length", str(len(data)))
            c.endheaders(data)
            r = c.getresponse()
            return r.status, r.read()
        finally:
            c.close()

    def mission(self, timeout_s=10.0):
        # Right after a start the loop may not have published yet: the state is null until then.
        end = time.monotonic() + timeout_s
        while True:
            st, body = self.request("GET", "/api/v1/state")
            state = json.loads(body) if st == 200 else None
            if isinstance(state, dict) or time.monotonic() > end:
                return state.get("mission") if isinstance(state, dict) else None
            time.sleep(0.01)  # polling another process's first publication

    def ws_upgrade(self, host=None, origin=None, key=None):
        s = socket.create_connection(("127.0.0.1", self.port), timeout=10)
        try:
            key = key or base64.b64encode(os.urandom(16)).decode()
            lines = [f"GET /ws HTTP/1.1", f"Host: {host or f'127.0.0.1:{self.port}'}", "Upgrade: websocket",
                     "Connection: Upgrade", f"Sec-WebSocket-Key: {key}", "Sec-WebSocket-Version: 13"]
            if origin:
                lines.append(f"Origin: {origin}")
            s.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
            head = s.recv(4096).decode(errors="replace")
            return int(head.split(" ", 2)[1]) if head.startswith("HTTP/1.1") else 0
        finally:
            s.close()


def route_csv(nodes, seed):
    rng = random.Random(seed)
    lines = ['# format: "magnav-route"', "# format_version: 1", f'# name: "kill-{seed}"', '# description: ""',
             "# spacing_m: 0.1", f"# node_count: {nodes}",
             "index,d_m,theta_rad,bz_gauss,theta_y_rad,gl_m,gr_m,x_m,y_m"]
    for i in range(nodes):
        d = 0.1 * i
        lines.append(f"{i},{d:.3f},0,{0.35 + 0.02 * rng.random():.5f},{0.4 + 0.01 * rng.random():.5f},1.5,2,{d:.3f},0")
    return "\n".join(lines) + "\n"


def case_cross_site(magnav, source, tmp):
    srv = Server(magnav, source, os.path.join(tmp, "xsite.db"))  # loopback, no token: the setup
    srv.start()
    try:
        evil = "http://evil.example"
        p = srv.port
        st, body = srv.request("POST", "/api/v1/routes/import?format=csv&name=xs", route_csv(50, 1),
                               {"Content-Type": "text/csv"})
        route_id = json.loads(body)["route_id"] if st == 201 else 1
        check("setup: import a route", st == 201, str(st))
        st, _ = srv.request("POST", "/api/v1/robot/estop", "", {"Content-Type": "text/plain"})
        check("a tokenless text/plain e-stop is obeyed (stopping is everyone's)", st == 200 and srv.mission() == "estopped",
              f"{st} {srv.mission()}")
        for label, headers, body in [
            ("release, Origin evil, text/plain", {"Origin": evil, "Content-Type": "text/plain"}, ""),
            ("release, no Origin, text/plain", {"Content-Type": "text/plain"}, ""),
            ("release, form body", {"Content-Type": "application/x-www-form-urlencoded"}, "to=idle"),
            ("release, multipart", {"Content-Type": "multipart/form-data; boundary=x"}, "--x--"),
            ("release, Origin null, JSON", {"Origin": "null"}, '{"to":"idle"}'),
            ("release, Origin evil, JSON", {"Origin": evil}, '{"to":"idle"}'),
            ("release, rebinding Host", {"Host": f"evil.example:{p}", "Origin": f"http://evil.example:{p}"}, '{"to":"idle"}'),
        ]:
            st, _ = srv.request("POST", "/api/v1/robot/release", body, headers)
            check(f"refused: {label}", st in (403, 415, 421) and srv.mission() == "estopped", f"{st} {srv.mission()}")
        st, _ = srv.request("POST", "/api/v1/robot/release", '{"to":"idle"}', {"Origin": f"http://127.0.0.1:{p}"})
        check("the dashboard's own origin releases", st == 200 and srv.mission() == "idle", f"{st} {srv.mission()}")
        run = json.dumps({"route_id": route_id, "speed_mps": 2.0})
        for label, headers in [("Origin evil, text/plain", {"Origin": evil, "Content-Type": "text/plain"}),
                               ("no Origin, text/plain", {"Content-Type": "text/plain"}),
                               ("rebinding Host", {"Host": f"evil.example:{p}", "Origin": f"http://evil.example:{p}"})]:
            st, _ = srv.request("POST", "/api/v1/runs", run, headers)
            check(f"no run started: {label}", st in (403, 415, 421) and srv.mission() == "idle", f"{st} {srv.mission()}")
        check("WS upgrade: rebinding Host and Origin refused",
              srv.ws_upgrade(host=f"evil.example:{p}", origin=f"http://evil.example:{p}") in (403, 421))
        check("WS upgrade: foreign Origin refused", srv.ws_upgrade(origin=evil) == 403)
        check("WS upgrade: bad Sec-WebSocket-Key refused", srv.ws_upgrade(key="not-base64-16-bytes") == 403)
        check("WS upgrade: own origin accepted", srv.ws_upgrade(origin=f"http://127.0.0.1:{p}") == 101)
        for path in ["/package.json", "/README.md", "/node_modules/ws/package.json", "/package-lock.json", "/tools/vendor.sh"]:
            st, _ = srv.request("GET", path)
            check(f"not served: {path}", st == 404, str(st))
        st, body = srv.request("POST", "/api/v1/scenarios/select", {"name": "/etc/passwd"})
        check("scenario by path refused, nothing echoed", st == 422 and b"root:" not in body, str(st))
        st, _ = srv.request("GET", "/api/v1/state", headers={"Host": "evil.example"})
        check("reads under a rebinding Host refused", st == 421, str(st))
    finally:
        srv.stop()


def case_stale_sensor(magnav, source, tmp):
    """A scenario fault silences the odometry for 6 s of the repeat run: the robot must stop with
    the reason (stop odometry_stale, speed 0) and go on when the sensor is back."""
    with open(os.path.join(source, "config", "scenarios", "small.json")) as f:
        sc = json.load(f)
    sc["faults"] = [{"sensor": "odometry", "from_seconds": 8.0, "to_seconds": 14.0,
                     "days": [sc.get("repeat_day", 1)]}]
    path = os.path.join(tmp, "stale.json")
    with open(path, "w") as f:
        json.dump(sc, f)
    srv = Server(magnav, source, os.path.join(tmp, "stale.db"), scenario=path, speed="4")
    srv.start()
    try:
        st, _ = srv.request("POST", "/api/v1/teach/start", {"name": "stale"})
        check("stale_sensor: teach started", st == 200, str(st))
        end = time.monotonic() + 120
        while time.monotonic() < end:
            state = json.loads(srv.request("GET", "/api/v1/state")[1])
            if state.get("mission") != "teaching":
                break
            time.sleep(0.1)  # polling another process
        st, body = srv.request("GET", "/api/v1/routes")
        routes = json.loads(body) if st == 200 else []
        check("stale_sensor: the route was taught", bool(routes), body.decode()[:200])
        if not routes:
            return
        st, body = srv.request("POST", "/api/v1/runs", {"route_id": routes[0]["id"], "method": "dcs"})
        check("stale_sensor: run started", st == 201, str(st))
        seen_stop, moved_after = None, False
        end = time.monotonic() + 60
        while time.monotonic() < end:
            state = json.loads(srv.request("GET", "/api/v1/state")[1])
            t = state.get("t_s") or 0.0
            v = (state.get("command") or {}).get("v_mps")
            if 9.0 < t < 13.5 and state.get("stop") not in (None, "none") and seen_stop is None:
                seen_stop = (state.get("stop"), v, state.get("mission"))
            if t > 16.0 and v and v > 0.1:
                moved_after = True
                break
            if state.get("mission") in ("done", "failed", "idle"):
                break
            time.sleep(0.05)  # polling another process
        check("stale_sensor: silenced odometry stops the robot with the reason",
              seen_stop is not None and seen_stop[0] == "odometry_stale" and seen_stop[1] == 0.0, repr(seen_stop))
        check("stale_sensor: it drives on once the sensor is back", moved_after)
    finally:
        srv.stop()


def integrity(db):
    c = sqlite3.connect(db, timeout=10)
    try:
        return c.execute("PRAGMA integrity_check").fetchone()[0]
    finally:
        c.close()


def case_kill_loop(magnav, source, tmp, kills, seed):
    rng = random.Random(seed)
    db = os.path.join(tmp, "kill.db")
    srv = Server(magnav, source, db, token="kill-token")
    acknowledged = {}  # (route_id, version) -> checksum
    estopped = False   # the last acknowledged e-stop state
    uncertain = False  # an e-stop or release was in flight at the kill: either outcome is right
    failures = 0
    lost_versions = 0
    latch_kills = 0
    t0 = time.monotonic()
    for k in range(kills):
        srv.start()
        # After the restart: everything acknowledged before is there, the e-stop as it was.
        m = srv.mission()
        if uncertain:
            estopped, uncertain = m == "estopped", False
        elif estopped:
            latch_kills += 1
            if m != "estopped":
                failures += 1
                print(f"FAIL kill {k}: e-stopped at the kill, came back {m}", flush=True)
        for (rid, ver), cs in acknowledged.items():
            st, body = srv.request("GET", f"/api/v1/routes/{rid}/versions")
            versions = {v["version"]: v.get("checksum") for v in json.loads(body)} if st == 200 else {}
            if versions.get(ver) != cs:
                lost_versions += 1
                print(f"FAIL kill {k}: route {rid} version {ver} lost or changed", flush=True)
        # Then a random mix of work, and a kill at a random moment within it.
        actions = rng.randint(1, 6)
        killer = threading.Timer(rng.uniform(0.0, 0.6), srv.kill)
        killer.start()
        try:
            for _ in range(actions):
                a = rng.random()
                if a < 0.45:
                    st, body = srv.request("POST", f"/api/v1/routes/import?format=csv&name=kill-{rng.randint(0, 3)}",
                                           route_csv(rng.randint(20, 3000), rng.randint(0, 10**9)),
                                           {"Content-Type": "text/csv"})
                    if st == 201:
                        j = json.loads(body)
                        acknowledged[(j["route_id"], j["version"])] = j["checksum"]
                elif a < 0.65:
                    uncertain = True
                    st, _ = srv.request("POST", "/api/v1/robot/estop", "")
                    uncertain = False
                    if st == 200:
                        estopped = True
                elif a < 0.8:
                    uncertain = True
                    st, _ = srv.request("POST", "/api/v1/robot/release", {"to": "idle"})
                    uncertain = False
                    if st == 200:
                        estopped = False
                else:
                    if acknowledged:
                        rid = rng.choice(list(acknowledged))[0]
                        srv.request("POST", "/api/v1/runs", {"route_id": rid, "method": "dcs"})
        except (OSError, http.client.HTTPException):
            pass  # the kill landed mid-request: nothing it did was acknowledged
        killer.join()
        srv.kill()
        ic = integrity(db)
        if ic != "ok":
            failures += 1
            print(f"FAIL kill {k}: integrity_check {ic}", flush=True)
    srv.start()
    final_estop = srv.mission() == "estopped"
    if uncertain:
        estopped = final_estop
    srv.stop()
    check(f"kill_loop: {kills} SIGKILLs, {len(acknowledged)} acknowledged versions, {latch_kills} kills while e-stopped "
          f"({time.monotonic() - t0:.0f} s)", failures == 0 and lost_versions == 0 and final_estop == estopped,
          f"{failures} failures, {lost_versions} versions lost")


def pct(v, q):
    v = sorted(v)
    return v[int(q * (len(v) - 1))] if v else float("nan")


def case_estop_load(magnav, source, tmp, estops, imports=2, exports=4):
    srv = Server(magnav, source, os.path.join(tmp, "load.db"), token="load-token", speed="1")
    srv.start()
    try:
        csv = route_csv(10000, 7)
        st, body = srv.request("POST", "/api/v1/routes/import?format=csv&name=load", csv, {"Content-Type": "text/csv"})
        check("estop_load: 10 000-node route imported", st == 201, str(st))
        rid = json.loads(body)["route_id"] if st == 201 else 1
        stop = threading.Event()
        counts = {"import": 0, "export": 0}

        # Each import a new version (an identical re-import of the latest is answered 200
        # unchanged and writes nothing): each loop cycles through its own contents, made before
        # the clock starts (generating them in the loop would hold the client's GIL).
        variants = [[route_csv(10000, 1000 * (k + 1) + j) for j in range(3)] for k in range(imports)]

        def importer(k):
            i = 0
            while not stop.is_set():
                i += 1
                body = variants[k][i % len(variants[k])]
                if srv.request("POST", "/api/v1/routes/import?format=csv&name=load", body, {"Content-Type": "text/csv"},
                               timeout=60)[0] == 201:
                    counts["import"] += 1

        def exporter():
            while not stop.is_set():
                if srv.request("GET", f"/api/v1/routes/{rid}/versions/1/export?format=json", timeout=60)[0] == 200:
                    counts["export"] += 1

        threads = [threading.Thread(target=importer, args=(k,)) for k in range(imports)] + \
                  [threading.Thread(target=exporter) for _ in range(exports)]
        for t in threads:
            t.start()
        time.sleep(1.0)  # let the load build up (a benchmark, not a synchronisation)
        lat = []
        for _ in range(estops):
            t = time.perf_counter()
            st, _ = srv.request("POST", "/api/v1/robot/estop", "")
            lat.append((time.perf_counter() - t) * 1e3)
            srv.request("POST", "/api/v1/robot/release", {"to": "idle"})
            time.sleep(0.03)  # spread the e-stops over the load (a benchmark, not a synchronisation)
        st, metrics = srv.request("GET", "/metrics")
        stop.set()
        for t in threads:
            t.join()
        def gauge(name):
            line = [l for l in metrics.decode().splitlines() if l.startswith(name + " ")]
            return float(line[0].split()[-1]) * 1e3 if line else float("nan")
        loop_p99 = gauge('magnav_loop_period_seconds{quantile="0.99"}')
        nice_applied = gauge('magnav_loop_nice_applied') / 1e3
        applied = [gauge(f'magnav_estop_applied_seconds{{quantile="{q}"}}') for q in ("0.5", "0.99", "1")]
        acked = [gauge(f'magnav_estop_acknowledged_seconds{{quantile="{q}"}}') for q in ("0.5", "0.99", "1")]
        print(f"estop_load: e-stop at the client p50 {pct(lat, 0.5):.2f} ms, p99 {pct(lat, 0.99):.2f} ms, max {max(lat):.2f} ms "
              f"(n={len(lat)}) with {imports} import + {exports} export loops ({counts['import']} imports, "
              f"{counts['export']} exports); in the server, to the robot stopped p50/p99/max "
              f"{applied[0]:.2f}/{applied[1]:.2f}/{applied[2]:.2f} ms, to the latch written (crash-safe) "
              f"{acked[0]:.2f}/{acked[1]:.2f}/{acked[2]:.2f} ms; loop period p99 {loop_p99:.2f} ms "
              f"(loop nice applied: {nice_applied:.0f})", flush=True)
        check("estop_load: every e-stop answered", len(lat) == estops)
    finally:
        srv.stop()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--magnav", default="build/magnav")
    ap.add_argument("--source", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    ap.add_argument("--kills", type=int, default=100)
    ap.add_argument("--estops", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", default="cross_site,kill_loop,stale_sensor,estop_load")
    a = ap.parse_args()
    magnav = os.path.abspath(a.magnav)
    tmp = tempfile.mkdtemp(prefix="magnav-reliability-")
    only = set(a.only.split(","))
    try:
        if "cross_site" in only:
            case_cross_site(magnav, a.source, tmp)
        if "kill_loop" in only:
            case_kill_loop(magnav, a.source, tmp, a.kills, a.seed)
        if "stale_sensor" in only:
            case_stale_sensor(magnav, a.source, tmp)
        if "estop_load" in only:
            case_estop_load(magnav, a.source, tmp, a.estops)
    except Exception as e:  # a case that cannot run is a failure, with the reason
        check("suite", False, repr(e))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    passed = sum(1 for r in RESULTS if r)
    failed = len(RESULTS) - passed
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
