"""tools/floors.py: the constraints ``make test-floors`` installs, one ``name==floor`` per declared dependency."""

import importlib.util
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _floors():
    spec = importlib.util.spec_from_file_location("floors_tool", ROOT / "tools" / "floors.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


floors = _floors()


def test_each_floor_becomes_a_pin():
    assert floors.floors(["numpy>=2.1.0", "opencv-python-headless >= 4.10.0.84", "av[extra]>=17.1.0"]) == [
        "numpy==2.1.0", "opencv-python-headless==4.10.0.84", "av[extra]==17.1.0"]  # the extra's own pins too


@pytest.mark.parametrize("req", ["numpy", "numpy>=2,<3", "numpy==2.1", "numpy>=2.1; python_version<'3.12'", "numpy~=2.1"])
def test_a_dependency_without_a_single_floor_is_refused(req):
    with pytest.raises(ValueError, match="floor"):
        floors.floors([req])


def test_every_dependency_of_pyproject_has_a_floor():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = project["dependencies"] + project["optional-dependencies"]["test"]
    p = subprocess.run([sys.executable, str(ROOT / "tools" / "floors.py"), "--extras", "test"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    pins = p.stdout.split()
    assert len(pins) == len(reqs) and all("==" in pin for pin in pins)
    assert "pillow==" in p.stdout.lower() and "tomli-w==" in p.stdout
