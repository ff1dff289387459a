"""The package is a well-formed ament_python package that colcon can build and `ros2 run` can start.

The real check installs the package into a temporary prefix exactly the way colcon's ament_python build
does (no --symlink-install), then resolves the executable the way `ros2 run` does and runs it from outside
the checkout, so that the data must come from the installed share directory.
"""
from __future__ import annotations

import configparser
import os
import subprocess
import sys
import sysconfig
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = "jog_prediction"
EXEC_DEPENDS = {
    "rclpy",
    "std_msgs",
    "sensor_msgs",
    "geometry_msgs",
    "trajectory_msgs",
    "visualization_msgs",
    "ament_index_python",
}
SHARED_TREES = ("config", "data")


def _manifest() -> ET.Element:
    return ET.parse(ROOT / "package.xml").getroot()


def test_package_xml_is_format_3_ament_python():
    root = _manifest()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == PKG
    assert root.findtext("export/build_type") == "ament_python"
    assert root.findtext("license") == "Apache-2.0"
    assert root.find("maintainer").get("email")
    exec_depends = {e.text for e in root.findall("exec_depend")}
    assert EXEC_DEPENDS <= exec_depends, f"missing exec_depend: {sorted(EXEC_DEPENDS - exec_depends)}"
    assert "python3-pytest" in {e.text for e in root.findall("test_depend")}


def test_ament_resource_marker_and_setup_cfg():
    assert (ROOT / "resource" / PKG).is_file()
    cfg = configparser.ConfigParser(interpolation=None)
    cfg.read(ROOT / "setup.cfg")
    assert cfg["develop"]["script_dir"] == f"$base/lib/{PKG}"
    assert cfg["install"]["install_scripts"] == f"$base/lib/{PKG}"


def test_readme_and_ci_use_the_same_commands():
    ci = (ROOT / ".ci" / "run").read_text()
    readme = (ROOT / "README.md").read_text()
    assert "make test" in ci
    assert "make test" in readme and "make demo" in readme
    assert os.access(ROOT / ".ci" / "run", os.X_OK)


def _shared_files() -> list[str]:
    """Relative paths of the files under config/ and data/ of the checkout (what setup.py ships)."""
    out = []
    for top in SHARED_TREES:
        for dirpath, dirnames, filenames in os.walk(ROOT / top):
            dirnames[:] = [d for d in dirnames if not d.startswith(".") and d != "__pycache__"]
            for f in filenames:
                if not f.startswith(".") and not f.endswith(".pyc"):
                    out.append(os.path.relpath(os.path.join(dirpath, f), ROOT))
    return sorted(out)


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory) -> dict[str, Path]:
    """Build and install like `colcon build` does for an ament_python package.

    colcon-core's PythonBuildTask runs, in the package's source directory, with <install>/lib/pythonX.Y/
    site-packages created and on PYTHONPATH:
        python setup.py egg_info --egg-base <build> build --build-base <build>/build
                        install --prefix <install> --record <build>/install.log
                        --single-version-externally-managed
    The setuptools pinned in requirements.txt (84.x) still has the `install` command: it warns that
    `setup.py install` is deprecated, but with --single-version-externally-managed it installs the modules
    into site-packages, the data_files under <install>/share and, honouring setup.cfg's
    [install] install_scripts, the console scripts into <install>/lib/jog_prediction/ - the layout
    `ros2 run` needs. If a future setuptools drops the command, this test fails at the first assertion.
    """
    base = tmp_path_factory.mktemp("colcon_ws")
    build_base = base / "build" / PKG
    install_base = base / "install" / PKG  # colcon's default isolated install layout
    python_lib = Path(sysconfig.get_path("purelib", "posix_prefix",
                                         vars={"base": str(install_base), "platbase": str(install_base)}))
    python_lib.mkdir(parents=True)
    build_base.mkdir(parents=True)
    env = dict(os.environ, PYTHONPATH=str(python_lib))

    commands = subprocess.run([sys.executable, "setup.py", "--help-commands"], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=60)
    assert commands.returncode == 0, commands.stderr
    for needed in ("egg_info", "build", "install"):
        assert f"\n  {needed} " in commands.stdout, f"setuptools has no `setup.py {needed}` any more"

    cmd = [sys.executable, "setup.py",
           "egg_info", "--egg-base", os.path.relpath(build_base, ROOT),
           "build", "--build-base", str(build_base / "build"),
           "install", "--prefix", str(install_base), "--record", str(build_base / "install.log"),
           "--single-version-externally-managed"]
    done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"colcon-style install failed:\n{done.stdout}\n{done.stderr}"
    return {"install": install_base, "python_lib": python_lib}


def _ros2run_executable(package: str, executable: str) -> str | None:
    """The executable `ros2 run <package> <executable>` would start (ros2run.api.get_executable_path)."""
    from ament_index_python.packages import get_package_prefix

    prefix = get_package_prefix(package)
    base_path = os.path.join(prefix, "lib", package)
    matches = []
    for dirpath, dirnames, filenames in os.walk(base_path):
        dirnames[:] = sorted(d for d in dirnames if d[0] != ".")
        for filename in sorted(filenames):
            path = os.path.join(dirpath, filename)
            if os.access(path, os.X_OK) and filename == executable:
                matches.append(path)
    assert len(matches) <= 1, f"ros2 run would refuse: several executables {matches}"
    return matches[0] if matches else None


def _entry_points(python_lib: Path) -> list[str]:
    egg_infos = list(python_lib.glob(f"{PKG}-*.egg-info"))
    assert len(egg_infos) == 1, egg_infos
    ep = configparser.ConfigParser(delimiters=("=",))
    ep.read(egg_infos[0] / "entry_points.txt")
    return list(ep["console_scripts"])


def test_colcon_install_layout(colcon_install, monkeypatch):
    install = colcon_install["install"]
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(install))
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    assert (install / "share" / "ament_index" / "resource_index" / "packages" / PKG).is_file()
    assert Path(get_package_prefix(PKG)) == install
    share = Path(get_package_share_directory(PKG))
    assert (share / "package.xml").is_file()

    expected = _shared_files()
    assert any(p.startswith("data/") for p in expected), "no data files in the checkout?"
    missing = [p for p in expected if not (share / p).is_file()]
    assert not missing, f"not installed under {share}: {missing}"

    scripts = _entry_points(colcon_install["python_lib"])
    assert "jog-model" in scripts
    for name in scripts:  # every registered command must be reachable by `ros2 run`
        assert _ros2run_executable(PKG, name) == str(install / "lib" / PKG / name), name
    assert not (install / "bin").exists(), "console scripts must go to lib/jog_prediction, not bin/"


def test_ros2_run_jog_model_summary_from_install(colcon_install, tmp_path, monkeypatch):
    install, python_lib = colcon_install["install"], colcon_install["python_lib"]
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(install))
    exe = _ros2run_executable(PKG, "jog-model")
    assert exe is not None, "ros2 run jog_prediction jog-model would not find the executable"

    # Run from a directory outside the checkout, with only the install on PYTHONPATH (as after
    # `source install/setup.bash`): the code and the data must both come from the install.
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "AMENT"))}
    env.update(PYTHONPATH=str(python_lib), AMENT_PREFIX_PATH=str(install))
    where = subprocess.run(
        [sys.executable, "-c",
         "import jog_prediction.resources as r; print(r.__file__); "
         "print(r.data_path('anthropometry/BSP_ZdeLeva.txt'))"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert where.returncode == 0, where.stderr
    module_file, data_file = where.stdout.split()
    assert Path(module_file).is_relative_to(python_lib), module_file
    assert Path(data_file).is_relative_to(install / "share" / PKG), data_file

    target = ROOT / "jog_prediction" / "cli" / "model_report.py"
    assert target.is_file(), f"{target.relative_to(ROOT)}, the target of the jog-model entry point, is missing"
    run = subprocess.run([exe, "summary"], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, f"jog-model summary failed (rc {run.returncode}):\n{run.stdout}\n{run.stderr}"
    from jog_prediction.model.joints import DOF_NAMES

    assert len(DOF_NAMES) == 55
    missing = [n for n in DOF_NAMES if n not in run.stdout]
    assert not missing, f"jog-model summary does not print the DOF names {missing}:\n{run.stdout}"


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "bench").glob("*.py")))
def test_every_bench_script_starts(script):
    """`make bench` runs each bench/*.py (long solves: not in the suite); each must at least import what it uses
    and parse its arguments."""
    proc = subprocess.run([sys.executable, str(ROOT / "bench" / script), "--help"], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "usage:" in proc.stdout
