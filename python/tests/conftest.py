"""Shared fixtures: the repository, the `monocle` CLI (for equality with the Python API), the
real sequences (MONOCLE_DATA) and a small rendered sequence."""

import os
import pathlib
import shutil
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def _cli():
    """The monocle binary: $MONOCLE_BIN, else the repository's release or debug build."""
    given = os.environ.get("MONOCLE_BIN")
    if given:
        return pathlib.Path(given)
    for profile in ("release", "debug"):
        p = REPO / "target" / profile / "monocle"
        if p.is_file():
            return p
    found = shutil.which("monocle")
    return pathlib.Path(found) if found else None


@pytest.fixture(scope="session")
def cli():
    path = _cli()
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("CI must have the monocle binary (cargo build -p monocle)")
        pytest.skip("the monocle binary is not built (cargo build -p monocle)")
    return path


@pytest.fixture(scope="session")
def data_dir():
    """MONOCLE_DATA (default ../shared/data beside the repository); skips without it, except
    under CI."""
    d = pathlib.Path(os.environ.get("MONOCLE_DATA", REPO.parent / "shared" / "data"))
    if not d.is_dir():
        if os.environ.get("CI"):
            pytest.fail(f"CI must have MONOCLE_DATA ({d})")
        pytest.skip(f"no real sequences at {d}")
    return d


@pytest.fixture(scope="session")
def rendered(cli, tmp_path_factory):
    """A rendered 40-frame image folder with ground truth."""
    out = tmp_path_factory.mktemp("rendered") / "seq"
    subprocess.run([str(cli), "render", "--frames", "40", str(out)], check=True, capture_output=True)
    return out


def run_cli(cli, *args):
    """Runs the CLI, failing with its stderr."""
    r = subprocess.run([str(cli), *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r
