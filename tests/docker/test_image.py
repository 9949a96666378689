"""The Docker image, built and run for real: HEALTHCHECK healthy, /api/health, non-root, and an
action without the control token refused (the image listens on all interfaces).

Needs a Docker daemon: the one DOCKER_HOST or the default socket points at, or — as root with
Debian's docker.io installed — a `dockerd --storage-driver=vfs` this module starts on a socket
of its own and stops again. Skipped when none can run. No image registry is needed: the base
image is made from Debian's packages once per machine (.ci/docker-base-image, tag below) and
the dependencies come from a wheelhouse built on the host (cached under ~/.cache/drilltwin);
after the first run only the application layer is rebuilt.

    DRILLTWIN_DOCKER_BASE   base image tag (default local/bookworm-python:3.11; e.g.
                            python:3.11-slim where a registry is reachable)
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import time
import tomllib
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from server.testing import stop_process

REPO = Path(__file__).resolve().parents[2]
BASE = os.environ.get("DRILLTWIN_DOCKER_BASE", "local/bookworm-python:3.11")
IMAGE = "drilltwin:test"
CONTEXT_ITEMS = ("Dockerfile", ".dockerignore", "pyproject.toml", "README.md")
CONTEXT_DIRS = ("sim_core", "server", "web", "scenarios")
CACHE = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "drilltwin"


def _docker(*args: str, env: dict, timeout: float = 60, check: bool = True):
    got = subprocess.run(
        ["docker", *args], env=env, timeout=timeout, capture_output=True, text=True
    )
    if check and got.returncode != 0:
        raise AssertionError(f"docker {' '.join(args)}: {got.stderr[-3000:]}{got.stdout[-2000:]}")
    return got


def _daemon_up(env: dict) -> bool:
    try:
        return _docker("info", env=env, timeout=20, check=False).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


@pytest.fixture(scope="module")
def docker_env():
    """Environment for `docker` commands that reach a running daemon (started here if need be)."""
    if shutil.which("docker") is None:
        pytest.skip("no docker command")
    env = {**os.environ, "DOCKER_BUILDKIT": "0"}  # the classic builder: no buildx needed
    if _daemon_up(env):
        yield env
        return
    if shutil.which("dockerd") is None or os.geteuid() != 0:
        pytest.skip("no Docker daemon, and none can be started (needs root and dockerd)")
    run = Path(tempfile.mkdtemp(prefix="drilltwin-dockerd-"))
    sock = run / "docker.sock"
    log = (run / "dockerd.log").open("w")
    proc = subprocess.Popen(
        [
            "dockerd",
            "--storage-driver=vfs",
            f"--host=unix://{sock}",
            f"--pidfile={run / 'dockerd.pid'}",
            f"--exec-root={run / 'exec'}",
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    env["DOCKER_HOST"] = f"unix://{sock}"
    t0 = time.monotonic()
    while not _daemon_up(env):
        if proc.poll() is not None or time.monotonic() - t0 > 60:
            proc.terminate()
            proc.wait(30)
            log.close()
            tail = (run / "dockerd.log").read_text()[-800:]
            shutil.rmtree(run, ignore_errors=True)
            pytest.skip(f"dockerd could not start here: {tail}")
        time.sleep(1)
    try:
        yield env
    finally:
        stop_process(proc, 60)
        log.close()
        shutil.rmtree(run, ignore_errors=True)


def _ensure_base(env: dict) -> None:
    if _docker("image", "inspect", BASE, env=env, check=False).returncode == 0:
        return
    if BASE != "local/bookworm-python:3.11" or shutil.which("debootstrap") is None:
        pytest.skip(f"base image {BASE} is missing and cannot be made here (debootstrap)")
    got = subprocess.run(
        [str(REPO / ".ci" / "docker-base-image"), BASE],
        env=env,
        capture_output=True,
        text=True,
        timeout=1200,
    )
    if got.returncode != 0:
        pytest.skip(f"could not make the base image: {got.stderr[-800:]}")


def _wheelhouse() -> Path:
    """Wheels of the dependencies, built on the host (the build has no network access)."""
    deps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    wanted = ["setuptools>=68", "wheel", *deps]
    key = hashlib.sha256("\n".join(wanted).encode()).hexdigest()[:12]
    out = CACHE / f"wheelhouse-{key}"
    if (out / "complete").exists():
        return out
    tmp = out.with_suffix(".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    got = subprocess.run(
        ["python3", "-m", "pip", "wheel", "-q", "-w", str(tmp), *wanted],
        capture_output=True,
        text=True,
        timeout=1200,
    )
    if got.returncode != 0:
        pytest.skip(f"could not build the wheelhouse: {got.stderr[-800:]}")
    (tmp / "complete").write_text("\n".join(wanted))
    shutil.rmtree(out, ignore_errors=True)
    tmp.rename(out)
    return out


def _context(wheels: Path) -> Path:
    ctx = Path(tempfile.mkdtemp(prefix="drilltwin-docker-ctx-"))
    for name in CONTEXT_ITEMS:
        shutil.copy2(REPO / name, ctx / name)
    for name in CONTEXT_DIRS:
        shutil.copytree(REPO / name, ctx / name, ignore=shutil.ignore_patterns("__pycache__"))
    (ctx / "wheelhouse").mkdir()
    for w in wheels.glob("*.whl"):
        shutil.copy2(w, ctx / "wheelhouse" / w.name)  # copy2 keeps mtimes: the layer cache hits
    return ctx


@pytest.fixture(scope="module")
def image(docker_env):
    _ensure_base(docker_env)
    ctx = _context(_wheelhouse())
    try:
        got = _docker(
            "build",
            "--build-arg",
            f"BASE_IMAGE={BASE}",
            "-t",
            IMAGE,
            str(ctx),
            env=docker_env,
            timeout=1800,
            check=False,
        )
    finally:
        shutil.rmtree(ctx, ignore_errors=True)
    assert got.returncode == 0, got.stdout[-3000:] + got.stderr[-3000:]
    yield IMAGE
    # earlier builds' layers (slow to delete with vfs; the next build's cache stays)
    with contextlib.suppress(subprocess.TimeoutExpired):
        _docker("image", "prune", "-f", env=docker_env, timeout=900, check=False)


@pytest.fixture(scope="module")
def container(docker_env, image):
    name = f"drilltwin-test-{os.getpid()}"
    _docker(
        "run",
        "-d",
        "--name",
        name,
        "-p",
        "127.0.0.1::8000",
        image,
        "--speed",
        "50",
        env=docker_env,
    )
    try:
        yield name
    finally:
        # vfs deletes the container's whole root file system: minutes on a loaded disk
        with contextlib.suppress(subprocess.TimeoutExpired):
            _docker("rm", "-f", name, env=docker_env, timeout=600, check=False)


def _inspect(name: str, env: dict, fmt: str) -> str:
    return _docker("inspect", "-f", fmt, name, env=env).stdout.strip()


def _wait_healthy(name: str, env: dict, timeout: float = 240.0) -> float:
    t0 = time.monotonic()
    while True:
        state = json.loads(_inspect(name, env, "{{json .State}}"))
        health = (state.get("Health") or {}).get("Status")
        if health == "healthy":
            return time.monotonic() - t0
        logs = _docker("logs", name, env=env, check=False)
        assert state["Running"], (
            f"the container stopped: {logs.stdout[-2000:]}{logs.stderr[-2000:]}"
        )
        assert health != "unhealthy", f"HEALTHCHECK failed: {state['Health']}"
        assert time.monotonic() - t0 < timeout, f"not healthy after {timeout} s ({health})"
        time.sleep(2)


def _url(name: str, env: dict) -> str:
    port = _docker("port", name, "8000/tcp", env=env).stdout.split()[0].rsplit(":", 1)[1]
    return f"http://127.0.0.1:{port}"


def _post(url: str, token: str | None = None) -> tuple[int, dict]:
    headers = {"Content-Type": "application/json"}
    if token:
        headers["Authorization"] = f"Bearer {token}"
    req = urllib.request.Request(url, data=b"{}", headers=headers, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.load(r)
    except urllib.error.HTTPError as exc:
        return exc.code, json.load(exc)


def test_image_runs_healthy_non_root_and_guards_actions(docker_env, container):
    took = _wait_healthy(container, docker_env)
    url = _url(container, docker_env)
    with urllib.request.urlopen(url + "/api/health", timeout=10) as r:
        h = json.load(r)
    assert h["status"] == "ok" and h["thread_alive"], h
    uid = _docker("exec", container, "id", "-u", env=docker_env).stdout.strip()
    assert uid != "0", "the service runs as root"
    assert _inspect(container, docker_env, "{{.Config.User}}") == "drilltwin"
    # listening on 0.0.0.0 without a given token: one is generated and printed at start-up
    logs = _docker("logs", container, env=docker_env)
    lines = [ln for ln in (logs.stdout + logs.stderr).splitlines() if "control token" in ln]
    assert lines, logs.stderr[-2000:]
    token = lines[0].split()[-1]
    code, body = _post(url + "/api/actions/pause")
    assert code == 401 and "token" in body["detail"]
    with urllib.request.urlopen(url + "/api/state", timeout=10) as r:  # reads stay open
        assert json.load(r)["status"]["state"] == "running"
    code, body = _post(url + "/api/actions/pause", token)
    assert code == 200 and body["status"]["state"] == "paused"
    print(f"healthy after {took:.0f} s")
