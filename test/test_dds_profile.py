"""The mtaps Fast DDS profile is an explicit call (nodes/dds_profile.py apply, made by each entry point before
rclpy.init), not an import side effect: importing every module of the rclpy shell leaves os.environ as it was.
In fresh processes, so that nothing this test process imported counts."""
import json
import subprocess
import sys
from pathlib import Path

from mtaps_ros.wheels import child_environment

PACKAGE = Path(__file__).resolve().parent.parent / "mtaps_ros"
VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
SHELL_MODULES = sorted({f"mtaps_ros.{package}.{path.stem}" for package in ("nodes", "cli")
                        for path in (PACKAGE / package).glob("*.py") if path.stem != "__init__"} | {"mtaps_ros.nodes"})


def run_python(code, **variables):
    env = child_environment(**variables)
    env.pop(VARIABLE, None)
    env.update(variables)
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_importing_the_rclpy_shell_changes_no_environment_variable():
    assert len(SHELL_MODULES) > 10, "too few modules found to be importing the shell"
    changed = run_python(f"""
import importlib, json, os
before = dict(os.environ)
for name in {SHELL_MODULES!r}:
    importlib.import_module(name)
after = dict(os.environ)
print(json.dumps(sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))))
""")
    assert changed == []


def test_apply_points_fast_dds_at_the_profile_and_a_variable_already_set_wins():
    code = """
import json, os
from pathlib import Path
from mtaps_ros.nodes import dds_profile
before = os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE")
dds_profile.apply()
path = os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"]
print(json.dumps([before, path, Path(path).read_text() == dds_profile.ANNOUNCEMENT_PROFILE if Path(path).exists() else None]))
"""
    before, path, is_the_profile = run_python(code)
    assert before is None and is_the_profile
    assert "leaseAnnouncement" in Path(path).read_text()
    assert run_python(code, **{VARIABLE: "/somewhere/else.xml"}) == ["/somewhere/else.xml", "/somewhere/else.xml", None]
