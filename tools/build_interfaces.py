#!/usr/bin/env python3
"""Build msg_schemas/ (mtaps_interfaces) with the ROS 2 Jazzy wheels and install it into this venv.

Run with the venv's python. It gets past the wheel pitfalls measured in shared/notes: the exported
rosidl python cmake files point at the wheel build machine's include paths, and rosidl needs
AMENT_PREFIX_PATH at build time.
"""
import os
import re
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy

ROOT = Path(__file__).resolve().parent.parent
PREFIX = Path(sys.prefix)
BUILD = ROOT / "build" / "mtaps_interfaces"
INCLUDE_PATHS = re.compile(r'INTERFACE_INCLUDE_DIRECTORIES "([^"]*)"')


def fix_exported_include_paths():
    """Point every *__rosidl_generator_pyExport.cmake at this interpreter's and numpy's include dirs."""
    wanted = f'INTERFACE_INCLUDE_DIRECTORIES "{sysconfig.get_paths()["include"]};{numpy.get_include()}"'
    for export in PREFIX.glob("share/*/cmake/export_*__rosidl_generator_pyExport.cmake"):
        text = export.read_text()
        fixed = INCLUDE_PATHS.sub(lambda m: wanted if "python3" in m.group(1) else m.group(0), text)
        if fixed != text:
            export.write_text(fixed)


def run(*cmd, env):
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, env=env)


def main():
    fix_exported_include_paths()
    env = dict(os.environ, AMENT_PREFIX_PATH=str(PREFIX), CMAKE_PREFIX_PATH=str(PREFIX))
    run("cmake", "-S", str(ROOT / "msg_schemas"), "-B", str(BUILD),
        f"-DCMAKE_PREFIX_PATH={PREFIX}", f"-DCMAKE_INSTALL_PREFIX={PREFIX}",
        f"-DPython3_EXECUTABLE={PREFIX / 'bin' / 'python'}", "-DBUILD_TESTING=OFF", env=env)
    run("cmake", "--build", str(BUILD), "-j2", env=env)
    run("cmake", "--install", str(BUILD), env=env)


if __name__ == "__main__":
    main()
