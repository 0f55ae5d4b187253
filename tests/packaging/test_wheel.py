"""The wheel installs and serves: built from a copy of this source tree, installed into a fresh
venv (with the system site-packages, so the dependencies are not downloaded again, but the
hilare code and static files are the wheel's), `hilare serve` from that venv answers /, /runs
and /static/... with 200."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import httpx
import pytest

from tests.support.server import serve

pytestmark = pytest.mark.wheel

REPO = Path(__file__).resolve().parents[2]
STEP_TIMEOUT_S = 300
COPY_IGNORE = shutil.ignore_patterns(
    ".git", "build", "dist", "*.egg-info", "__pycache__", ".*_cache", ".hypothesis", "hilare-data"
)


def run(*command: str | Path, cwd: Path) -> None:
    done = subprocess.run(
        [str(c) for c in command],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=STEP_TIMEOUT_S,
        env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
    )
    assert done.returncode == 0, f"{command}:\n{done.stdout}\n{done.stderr}"


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> Path:
    """A fresh venv with the wheel of this tree installed."""
    root = tmp_path_factory.mktemp("wheel")
    source = root / "src"
    shutil.copytree(REPO, source, ignore=COPY_IGNORE)
    run(
        sys.executable,
        "-m",
        "pip",
        "wheel",
        "--no-deps",
        "--no-build-isolation",
        "-w",
        root / "dist",
        source,
        cwd=root,
    )
    (wheel,) = (root / "dist").glob("hilare-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for static in ("index.html", "app.js", "style.css"):
        assert f"app/static/{static}" in names
    for preset in ("step", "rectangle", "so", "prm"):
        assert f"hilare_core/scenarios/{preset}.json" in names
    env_dir = root / "venv"
    run(sys.executable, "-m", "venv", "--system-site-packages", env_dir, cwd=root)
    python = env_dir / "bin" / "python"
    run(
        python,
        "-m",
        "pip",
        "install",
        "--no-deps",
        "--no-index",
        "--force-reinstall",
        wheel,
        cwd=root,
    )
    return env_dir


def test_the_installed_code_is_the_wheels(venv, tmp_path):
    where = subprocess.run(
        [
            venv / "bin" / "python",
            "-c",
            "import app, hilare_core; print(app.__file__); print(hilare_core.__file__)",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=STEP_TIMEOUT_S,
        env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
    )
    assert where.returncode == 0, where.stderr
    for line in where.stdout.split():
        assert Path(line).is_relative_to(venv), line


def test_hilare_serve_from_the_venv_serves_pages_and_static_files(venv, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    hilare = (str(venv / "bin" / "hilare"),)
    with serve(tmp_path / "data", command=hilare, env=env, cwd=tmp_path) as base:
        with httpx.Client(base_url=base, timeout=60) as http:
            pages = ("/", "/runs", "/static/app.js", "/static/style.css", "/api/health")
            pages += ("/scene/keys.js",)  # the scene page's keyboard script, app/scene/keys.js
            for path in (*pages, "/api/presets/so"):
                response = http.get(path)
                assert response.status_code == 200, (path, response.text[:200])
            assert "<script" in http.get("/runs").text
            expected = (REPO / "static" / "app.js").read_bytes()
            assert http.get("/static/app.js").content == expected
