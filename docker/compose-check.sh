#!/usr/bin/env bash
# Brings docker/compose.scale.yaml up (PostgreSQL, servers a and b, two worker processes, the
# nginx proxy) under a project of its own, on a free loopback port, and checks it through the
# proxy alone: sessions made there land on both servers, each with its server's id prefix, and
# their routes and WebSockets reach that server (GET and DELETE of /api/sessions/ID, a WebSocket
# handshake on ws_url with the browser's Origin, hello and start); the wrong server refuses the
# DELETE (421 other_server), so the answers prove the routing; GET /api/sessions lists both
# servers' running sessions; a small batch is finished by the worker processes (the servers have
# no job threads) and each job names its worker. Then the stack and its volumes are removed.
# Prints each stage's wall time. See docs/DOCKER.md.
# usage (from anywhere, with a running engine): docker/compose-check.sh [--keep] [--no-build]
#   --keep      leave the stack running afterwards (prints how to remove it)
#   --no-build  use the images as they are (rovlab, rovlab-postgres, rovlab-proxy)
#   ROVLAB_COMPOSE="docker compose"   the compose to run (default docker-compose; both work)
#   ROVLAB_BUILD_NETWORK=host|default the build's network; default: host when the engine has
#               no default bridge (dockerd --bridge=none), where a RUN step has no network else
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(dirname "$here")
keep=0; build=1
for a in "$@"; do
  case $a in --keep) keep=1 ;; --no-build) build=0 ;; *) echo "usage: $0 [--keep] [--no-build]" >&2; exit 2 ;; esac
done
read -r -a compose <<<"${ROVLAB_COMPOSE:-docker-compose}"
project=${ROVLAB_CHECK_PROJECT:-rovlabcheck$$}
log() { echo "compose-check: $*"; }
docker info >/dev/null 2>&1 || { log "no Docker engine answers (docker info)"; exit 1; }

port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
export ROVLAB_PUBLISH=127.0.0.1:$port
ROVLAB_ADMIN_KEY=$(python3 -c 'import secrets; print(secrets.token_hex(24))')
ROVLAB_DB_PASSWORD=$(python3 -c 'import secrets; print(secrets.token_hex(24))')
export ROVLAB_ADMIN_KEY ROVLAB_DB_PASSWORD
unset ROVLAB_PUBLIC_URL ROVLAB_SERVER_WORKERS ROVLAB_WORKER_THREADS

files=(-f "$here/compose.scale.yaml")
tmp=$(mktemp -d)
net=${ROVLAB_BUILD_NETWORK:-}
if [[ -z $net ]]; then docker network inspect bridge >/dev/null 2>&1 && net=default || net=host; fi
if [[ $net == host ]]; then
  # the same builds on the host's network (only the build: the stack keeps its own networks)
  cat >"$tmp/build-host.yaml" <<YAML
x-build: &build
  context: $root
  dockerfile: docker/Dockerfile
  target: runtime
  network: host
services:
  server-a: {build: *build}
  server-b: {build: *build}
  worker-1: {build: *build}
  worker-2: {build: *build}
  postgres: {build: {context: $here/postgres, network: host}}
  proxy: {build: {context: $here/proxy, network: host}}
YAML
  files+=(-f "$tmp/build-host.yaml")
fi
dc() { "${compose[@]}" -p "$project" "${files[@]}" "$@"; }

stage_names=(); stage_secs=(); volumes_before=()
stage() { stage_names+=("$1"); stage_secs+=("$2"); log "$1: ${2}s"; }
finish() {
  rc=$?
  if ((rc != 0)); then
    log "FAILED; the last lines of each service's log:"
    dc logs --no-color --tail 15 2>&1 | sed 's/^/  /' || true
  fi
  if [[ $keep == 1 && $rc == 0 ]]; then
    log "left running: http://127.0.0.1:$port, admin key $ROVLAB_ADMIN_KEY (remove: ${compose[*]} -p $project -f $here/compose.scale.yaml down -v)"
  else
    SECONDS=0
    dc down -v --remove-orphans >"$tmp/down.log" 2>&1 || cat "$tmp/down.log"
    # the project's named volumes and any anonymous one its containers made (an image's VOLUME)
    left=$( (docker volume ls -q --filter "label=com.docker.compose.project=$project"
             comm -13 <(printf '%s\n' "${volumes_before[@]}" | sort) <(docker volume ls -q | sort)) | sort -u | wc -l)
    log "down -v: ${SECONDS}s, volumes left: $left"
    ((left == 0)) || rc=1
  fi
  rm -rf "$tmp"
  if ((rc == 0)); then
    log "passed ($(for i in "${!stage_names[@]}"; do printf '%s %ss; ' "${stage_names[$i]}" "${stage_secs[$i]}"; done | sed 's/; $//'))"
  fi
  exit $rc
}
trap finish EXIT

log "$("${compose[@]}" version 2>/dev/null | head -1), project $project, proxy on $ROVLAB_PUBLISH, builds on the $net network"
dc config -q
if [[ $build == 1 ]]; then
  SECONDS=0
  dc build >"$tmp/build.log" 2>&1 || { tail -30 "$tmp/build.log"; log "build failed"; exit 1; }
  stage build $SECONDS
fi

mapfile -t volumes_before < <(docker volume ls -q)
SECONDS=0
dc up -d --no-build >"$tmp/up.log" 2>&1 || { cat "$tmp/up.log"; log "up failed"; exit 1; }
for _ in $(seq 1 120); do curl -fsS -o /dev/null "http://$ROVLAB_PUBLISH/api/health" 2>/dev/null && break; sleep 0.5; done
curl -fsS -o /dev/null "http://$ROVLAB_PUBLISH/api/health" || { log "no /api/health through the proxy"; exit 1; }
stage "up (PostgreSQL healthy, servers healthy, proxy answering)" $SECONDS
dc ps

SECONDS=0
BASE=http://$ROVLAB_PUBLISH COMPOSE_ARGV=$(python3 -c 'import json,sys; print(json.dumps(sys.argv[1:]))' \
  "${compose[@]}" -p "$project" "${files[@]}") python3 - <<'PY'
import base64, hashlib, json, os, socket, subprocess, sys, threading, time, urllib.error, urllib.request

base = os.environ["BASE"]
key = os.environ["ROVLAB_ADMIN_KEY"]
dc = json.loads(os.environ["COMPOSE_ARGV"])
hostport = base.split("//", 1)[1]
host, port = hostport.rsplit(":", 1)


def say(*a):
    print("compose-check:", *a, flush=True)


def fail(msg):
    say("FAILED:", msg)
    sys.exit(1)


def req(method, path, body=None, admin=False, token=None):
    h = {}
    if body is not None:
        h["Content-Type"] = "application/json"
    if admin:
        h["Authorization"] = "Bearer " + key
    if token:
        h["Authorization"] = "Bearer " + token
    r = urllib.request.Request(base + path, method=method, headers=h,
                               data=None if body is None else json.dumps(body).encode())
    try:
        with urllib.request.urlopen(r, timeout=30) as resp:
            data = resp.read()
            return resp.status, json.loads(data) if data else None
    except urllib.error.HTTPError as e:
        data = e.read()
        try:
            return e.code, json.loads(data)
        except ValueError:
            return e.code, data.decode(errors="replace")


def exec_in(service, *argv):
    return subprocess.run(dc + ["exec", "-T", service] + list(argv), capture_output=True, text=True, timeout=60)


class WebSocket:
    """A client of RFC 6455 as a browser on the proxy's address would be (Origin, masked frames)."""

    def __init__(self, url):
        if url.startswith(("http://", "ws://")):
            url = "/" + url.split("//", 1)[1].split("/", 1)[1]
        self.sock = socket.create_connection((host, int(port)), timeout=10)
        k = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET {url} HTTP/1.1\r\nHost: {hostport}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {k}\r\nSec-WebSocket-Version: 13\r\n"
                           f"Origin: {base}\r\n\r\n").encode())
        buf = b""
        while b"\r\n\r\n" not in buf:
            chunk = self.sock.recv(4096)
            if not chunk:
                fail(f"the WebSocket handshake on {url} closed: {buf[:200]!r}")
            buf += chunk
        head, self.buf = buf.split(b"\r\n\r\n", 1)
        lines = head.decode(errors="replace").split("\r\n")
        self.status = lines[0]
        hdr = {l.split(":", 1)[0].strip().lower(): l.split(":", 1)[1].strip() for l in lines[1:] if ":" in l}
        if " 101 " not in lines[0] + " ":
            fail(f"WebSocket upgrade on {url} answered {lines[0]!r}")
        want = base64.b64encode(hashlib.sha1((k + "258EAFA5-E914-47DA-95CA-C5AB0DC85B11").encode()).digest()).decode()
        if hdr.get("sec-websocket-accept") != want:
            fail(f"Sec-WebSocket-Accept {hdr.get('sec-websocket-accept')!r}, not {want!r}")
        self.messages = []
        self.closed = None
        self.lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _need(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise EOFError
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def _read(self):
        self.sock.settimeout(None)
        parts = b""   # a message in fragments (FIN unset) until its last
        try:
            while True:
                b0, b1 = self._need(2)
                n = b1 & 0x7F
                if n == 126:
                    n = int.from_bytes(self._need(2), "big")
                elif n == 127:
                    n = int.from_bytes(self._need(8), "big")
                payload = self._need(n)
                op = b0 & 0x0F
                if op == 8:
                    self.closed = int.from_bytes(payload[:2], "big") if len(payload) >= 2 else 1005
                    return
                if op == 9:
                    self._send(10, payload)
                elif op in (0, 1):
                    parts += payload
                    if b0 & 0x80:
                        with self.lock:
                            self.messages.append(json.loads(parts))
                        parts = b""
        except (EOFError, OSError):
            self.closed = self.closed or 1006

    def _send(self, op, payload):
        mask = os.urandom(4)
        n = len(payload)
        head = bytes([0x80 | op]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + n.to_bytes(2, "big"))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def send(self, obj):
        self._send(1, json.dumps(obj).encode())

    def wait_for(self, pred, what, timeout=10):
        end = time.time() + timeout
        while time.time() < end:
            with self.lock:
                for m in self.messages:
                    if pred(m):
                        return m
            if self.closed:
                break
            time.sleep(0.05)
        fail(f"no {what} on the WebSocket (closed: {self.closed}; seen: {[m.get('type') for m in self.messages][:10]})")


t0 = time.time()
# 1. sessions through the proxy: the round robin puts them on both servers
sessions = []
while len({s["id"].split("-", 1)[0] for s in sessions}) < 2 and len(sessions) < 8:
    st, s = req("POST", "/api/sessions", {})
    if st != 201:
        fail(f"POST /api/sessions: {st} {s}")
    sessions.append(s)
prefixes = sorted({s["id"].split("-", 1)[0] for s in sessions})
if prefixes != ["a", "b"]:
    fail(f"sessions made through the proxy are all on {prefixes}: {[s['id'] for s in sessions]}")
say(f"{len(sessions)} sessions through the proxy: {', '.join(s['id'] for s in sessions)} (ws_url {sessions[0]['ws_url'].split('?')[0]}?token=...)")

# 2. each session's routes reach its server: GET (its entry names that server), the WebSocket
# (a server that does not hold the session has no socket for it), start
one = {}
for s in sessions:
    one.setdefault(s["id"].split("-", 1)[0], s)
sockets = {}
for name, s in sorted(one.items()):
    for _ in range(4):   # the same answer however often (the round robin would alternate)
        st, got = req("GET", f"/api/sessions/{s['id']}")
        # (the server holding a session leaves `server` out of its own answer, so only a
        # wrong one would fail here)
        if st != 200 or got.get("id") != s["id"] or got.get("server", name) != name:
            fail(f"GET /api/sessions/{s['id']}: {st} {got}")
    ws = WebSocket(s["ws_url"])
    hello = ws.wait_for(lambda m: m.get("type") == "hello", "hello")
    if hello.get("session") != s["id"]:
        fail(f"hello of {hello.get('session')} on the socket of {s['id']}")
    ws.send({"type": "start"})
    ws.wait_for(lambda m: m.get("type") == "status" and m.get("state") == "running", "status running")
    ws.wait_for(lambda m: m.get("type") == "frame", "a frame")
    sockets[name] = ws
    say(f"server {name}: GET /api/sessions/{s['id']} 200 x4 (state {got['state']}); WebSocket {ws.status.split(' ', 1)[1]}, hello, start, frames")

# 3. the session list spans the servers: every answer (the round robin asks both) has both
ids = {s["id"] for s in one.values()}
deadline = time.time() + 15
answers = []
while True:
    answers = []
    for _ in range(4):
        st, got = req("GET", "/api/sessions")
        if st != 200:
            fail(f"GET /api/sessions: {st} {got}")
        answers.append({e["id"]: e.get("server") for e in got["sessions"]})
    if all(ids <= set(a) for a in answers):
        break
    if time.time() > deadline:
        fail(f"GET /api/sessions does not list both servers' running sessions {sorted(ids)}: {answers}")
    time.sleep(0.5)
say(f"GET /api/sessions x4: each lists {sorted(ids)} with servers {sorted(set(answers[0][i] for i in ids))}")

# 4. the wrong server refuses a session's DELETE (so the proxy's 200 below is the routing's)
a_session = one["a"]
r = exec_in("server-a", "curl", "-s", "-o", "/dev/null", "-w", "%{http_code}", "-X", "DELETE",
            "-H", "Authorization: Bearer " + a_session["token"], f"http://server-b:8080/api/sessions/{a_session['id']}")
if r.stdout.strip() != "421":
    fail(f"DELETE of {a_session['id']} sent straight to server b: {r.stdout!r} {r.stderr!r}, not 421")
say(f"DELETE /api/sessions/{a_session['id']} sent to server b itself: 421 other_server")

# 5. a small batch, finished by the worker processes
st, scen = req("GET", "/api/scenarios")
preset = "paper_marks_inboard"   # the paper's path of marks: every mode teleoperated, identifiable
if preset not in [p["name"] for p in scen["scenarios"]]:
    fail(f"no preset {preset} in GET /api/scenarios: {scen}")
tb = time.time()
st, batch = req("POST", "/api/batches", {"name": "compose-check", "scenarios": [preset], "duration": 100,
                                          "sweep": {"seed": {"from": 1, "to": 6}}, "identify": {"method": "time"}},
                admin=True)
if st != 201:
    fail(f"POST /api/batches: {st} {batch}")
bid = batch["id"]
while True:
    st, b = req("GET", f"/api/batches/{bid}", admin=True)
    if st != 200:
        fail(f"GET /api/batches/{bid}: {st} {b}")
    if b["status"] in ("done", "failed", "cancelled"):
        break
    if time.time() - tb > 300:
        fail(f"batch {bid} not done after 300 s: {b['status']} {b['counts']}")
    time.sleep(0.5)
counts = {kind: {k: n for k, n in c.items() if n} for kind, c in b["counts"].items()}
if b["status"] != "done" or counts.get("simulate") != {"done": 6} or counts.get("identify") != {"done": 6}:
    fail(f"batch {bid}: {b['status']} {counts} {b.get('error')}")
r = exec_in("postgres", "psql", "-U", "postgres", "-d", "rovlab", "-At", "-F", " ", "-c",
            f"SELECT kind, split_part(worker, ':', 1), count(*) FROM jobs WHERE batch_id = {bid} GROUP BY 1, 2 ORDER BY 1, 2")
if r.returncode != 0:
    fail(f"psql: {r.stderr}")
rows = [l.split() for l in r.stdout.split("\n") if l.strip()]
hosts = {row[1] for row in rows}
if not hosts or not hosts <= {"worker-1", "worker-2"}:
    fail(f"the batch's jobs were run by {hosts}, not the worker processes: {rows}")
say(f"batch {bid} ({preset} x 6 seeds, 100 s each, identify time): done in {time.time() - tb:.1f} s through the proxy; "
    f"6 simulate + 6 identify done; jobs by worker: " + ", ".join(f"{k} {h} {n}" for k, h, n in rows))
if len(hosts) < 2:
    say("note: one worker process took every job of this small batch")

# 6. end: every session's DELETE through the proxy reaches its server (another would say 421)
for s in sessions:
    st, got = req("DELETE", f"/api/sessions/{s['id']}", token=s["token"])
    if st != 200:
        fail(f"DELETE /api/sessions/{s['id']} through the proxy: {st} {got}")
for name, ws in sockets.items():
    end = ws.wait_for(lambda m: m.get("type") == "end", "end")
    if end.get("status") != "aborted" or not end.get("run_id"):
        fail(f"end on server {name}: {end}")
st, left = req("GET", "/api/sessions")
still = [e["id"] for e in left["sessions"] if e["id"] in {s["id"] for s in sessions}]
if still:
    fail(f"sessions still listed after their DELETE: {still}")
say(f"DELETE of all {len(sessions)} sessions through the proxy: 200; the two live runs stored as aborted; none listed")
PY
stage "checks through the proxy" $SECONDS
