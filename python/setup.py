"""Copies libglints.so into the package when it is built: from $GLINTS_LIBRARY, else from
the source tree's target/release (after `cargo build --release`). Without either the
package installs without it and looks for the library at import time (glints/_capi.py)."""
import os
import shutil

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))


class BuildPy(build_py):
    def run(self):
        super().run()
        source = os.environ.get("GLINTS_LIBRARY") or os.path.join(HERE, "..", "target", "release",
                                                                  "libglints.so")
        if os.path.exists(source):
            target = os.path.join(self.build_lib, "glints", "libglints.so")
            shutil.copyfile(source, target)
            print(f"glints: bundled {os.path.realpath(source)}")
        else:
            print("glints: no libglints.so to bundle; set GLINTS_LIBRARY at run time")


setup(cmdclass={"build_py": BuildPy})
