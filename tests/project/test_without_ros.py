"""Issue 22: without any ros-* wheel, `acm_vehicle_model` and `driver_scenarios` install and
import, and `bag-tools metrics` / `bag-tools report` run on a committed bag of a real graph run
(tests/data/bags/lane_change_short, see tests/data/README.md).

The venv without ROS is made offline in a few seconds: `python -m venv --without-pip` from the
base interpreter of this venv, plus a `.pth` naming a directory of symlinks to the top-level
files of this venv's third-party distributions, minus every file the ros-* wheels install (read
from their RECORD files, including the egg-info distributions they carry) and minus the
project's own packages. The three packages are installed into it from copies of their
directories (see `install`: pip when it can build them offline, else `setup.py install` as
colcon does)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.helpers import bag_tools

pytestmark = pytest.mark.slow  # a venv of its own, and bag-tools in it (~15 s)

REPO = Path(__file__).resolve().parents[2]
BAG = REPO / "tests" / "data" / "bags" / "lane_change_short"
PACKAGES = (REPO / "src" / "acm_vehicle_model", REPO / "src" / "driver_scenarios",
            REPO / "bag_tools")
PROJECT = {p.name for p in (REPO / "src").iterdir() if (p / "setup.py").is_file()} | {"bag_tools"}

# Run in this venv with a clean environment (no PYTHONPATH: colcon's install/ is not seen):
# for every distribution not installed by a ros-* wheel, its top-level names in site-packages.
# A ros-* wheel's RECORD also lists the egg-info distributions it carries (rclpy, std_msgs,
# rosidl_*, ...): those are excluded by their metadata directory.
LISTER = r"""
import importlib.metadata as md, json
from pathlib import Path, PurePosixPath

def tops(dist):
    return {PurePosixPath(str(f)).parts[0] for f in dist.files or ()} - {".."}

dists = list(md.distributions())
ros = [d for d in dists if (d.metadata["Name"] or "").lower().startswith(("ros-", "ros_"))]
ros_tops = set().union(*map(tops, ros))
keep, dropped = {}, []
for d in dists:
    meta = Path(d._path).name  # its .dist-info / .egg-info directory
    if d in ros or meta in ros_tops:
        dropped.append(d.metadata["Name"])
        continue
    for top in tops(d) | {meta}:
        keep[top] = str(d.locate_file(top))
print(json.dumps({"ros": dropped, "ros_tops": sorted(ros_tops), "keep": keep}))
"""


@dataclass(frozen=True)
class Venv:
    root: Path
    env: dict[str, str]

    def run(self, *argv: str, cwd: Path | None = None,
            timeout: float = 120) -> subprocess.CompletedProcess[str]:
        return subprocess.run(list(argv), capture_output=True, text=True, env=self.env,
                              cwd=cwd or self.root, timeout=timeout, check=False)

    def python(self, *argv: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
        return self.run(str(self.root / "bin" / "python"), *argv, cwd=cwd)


def clean_env(venv: Path) -> dict[str, str]:
    """From scratch: no PYTHONPATH, no AMENT_PREFIX_PATH, nothing of install/ or .venv."""
    return {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": os.environ.get("HOME", str(venv)),
            "LANG": "C.UTF-8", "MPLBACKEND": "Agg",
            "PYTHONDONTWRITEBYTECODE": "1",  # nothing written into the shared site-packages
            "PIP_CONFIG_FILE": os.devnull, "PIP_DISABLE_PIP_VERSION_CHECK": "1",
            "PIP_NO_INPUT": "1"}


def third_party(root: Path) -> None:
    """This venv's non-ROS third-party top-level files, as symlinks in ``root``."""
    env = clean_env(Path(sys.prefix))
    listed = json.loads(subprocess.run([sys.executable, "-I", "-c", LISTER], env=env,
                                       capture_output=True, text=True, check=True,
                                       timeout=60).stdout)
    assert listed["ros"], "no ros-* distribution found: is this the project's venv?"
    root.mkdir()
    for top, target in sorted(listed["keep"].items()):
        name = top.split("-")[0].split(".")[0]
        if (top in listed["ros_tops"] or name in PROJECT or top == "__pycache__"
                or top.endswith(".pth") or (root / top).exists()):
            continue
        (root / top).symlink_to(target)


@pytest.fixture(scope="module")
def venv(tmp_path_factory: pytest.TempPathFactory) -> Venv:
    tmp = tmp_path_factory.mktemp("no_ros")
    root = tmp / "venv"
    base = sys._base_executable  # type: ignore[attr-defined]  # the interpreter of this venv
    subprocess.run([base, "-m", "venv", "--without-pip", str(root)], check=True, timeout=60,
                   env=clean_env(root))
    third_party(tmp / "site")
    (site,) = root.glob("lib/python3.*/site-packages")
    (site / "acm_third_party.pth").write_text(f"{tmp / 'site'}\n")
    venv = Venv(root, clean_env(root))

    copies = []
    for package in PACKAGES:  # copies: the build's artefacts stay out of the tree
        copies.append(tmp / "src" / package.name)
        shutil.copytree(package, copies[-1], ignore=shutil.ignore_patterns(
            "build", "*.egg-info", "__pycache__"))
    install(venv, copies)
    return venv


def install(venv: Venv, copies: list[Path]) -> None:
    """pip, if it can build a setup.py project here: that needs `bdist_wheel` (the `wheel`
    distribution, or setuptools >= 70.1), which the pinned venv does not hold (setuptools
    65.5, no wheel) and which cannot be fetched offline. Otherwise what colcon runs for an
    ament_python package: `setup.py install --single-version-externally-managed`."""
    bdist_wheel = venv.python("-c", "import importlib.metadata as md, sys; sys.exit(not any("
                              "e.name == 'bdist_wheel' for e in "
                              "md.entry_points(group='distutils.commands')))")
    if bdist_wheel.returncode == 0:
        proc = venv.python("-m", "pip", "install", "--no-deps", "--no-build-isolation",
                           "--no-index", "--no-cache-dir", *map(str, copies))
        assert proc.returncode == 0, proc.stdout + proc.stderr
        return
    for copy in copies:  # the console scripts in bin/, not in setup.cfg's ament lib/<package>/
        proc = venv.python("setup.py", "install", "--single-version-externally-managed",
                           "--record", str(copy / "installed.txt"),
                           "--install-scripts", str(venv.root / "bin"), cwd=copy)
        assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_venv_has_no_ros(venv: Venv) -> None:
    for module in ("rclpy", "std_msgs", "ament_index_python", "acm_ros"):
        proc = venv.python("-c", f"import {module}")
        assert proc.returncode == 1
        assert f"ModuleNotFoundError: No module named '{module}'" in proc.stderr, proc.stderr
    proc = venv.python("-c", "import importlib.metadata as md; "
                       "print('\\n'.join(d.metadata['Name'] for d in md.distributions()))")
    names = proc.stdout.split()
    assert proc.returncode == 0 and "numpy" in names and "rosbags" in names, proc.stderr
    assert not [n for n in names if n.lower().startswith(("ros-", "ros_", "rclpy", "std_msgs"))]


def test_the_model_and_the_scenarios_import(venv: Venv) -> None:
    proc = venv.python(
        "-c",
        "import acm_vehicle_model, acm_vehicle_model.params, acm_vehicle_model.plant\n"
        "import driver_scenarios\n"
        "from driver_scenarios import manoeuvres\n"
        "manoeuvres.get('lane_change')\n"
        "print(acm_vehicle_model.__file__, driver_scenarios.__file__)\n")
    assert proc.returncode == 0, proc.stderr
    for path in proc.stdout.split():  # the installed copies, not the tree or install/
        assert Path(path).is_relative_to(venv.root), proc.stdout


def test_bag_tools_metrics_equals_the_main_environment(venv: Venv, tmp_path: Path) -> None:
    bag = tmp_path / BAG.name
    shutil.copytree(BAG, bag)
    proc = venv.run("bag-tools", "metrics", str(bag), "--json")
    assert proc.returncode == 0, proc.stderr
    assert Path(shutil.which("bag-tools", path=venv.env["PATH"]) or "").is_relative_to(venv.root)
    main = bag_tools("metrics", str(bag), "--json")
    assert main.returncode == 0, main.stderr
    metrics = json.loads(proc.stdout)
    assert metrics == json.loads(main.stdout)
    assert metrics["complete"] and metrics["steps"] == 80 and metrics["yaw_rate_peak_deg_s"] > 0


def test_bag_tools_report_writes_the_report(venv: Venv, tmp_path: Path) -> None:
    bag, out = tmp_path / BAG.name, tmp_path / "report"
    shutil.copytree(BAG, bag)
    proc = venv.run("bag-tools", "report", str(bag), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert (out / "report.md").stat().st_size > 0
    assert len(list(out.glob("*.png"))) >= 1
