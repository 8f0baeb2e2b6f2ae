"""Build hook: ship ``segflow_mpi_preload.pth`` at the top of site-packages.

Everything else about the package is in ``pyproject.toml``; a ``.pth`` file must sit in the
site-packages folder itself, where no package-data setting can put it, so ``build_py`` copies
it into the build tree's root, which becomes the wheel's purelib root.
"""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

PTH = "segflow_mpi_preload.pth"


class BuildPyWithPth(build_py):
    def run(self) -> None:
        super().run()
        self.copy_file(str(Path(PTH)), str(Path(self.build_lib) / PTH))

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        return [*super().get_outputs(include_bytecode), str(Path(self.build_lib) / PTH)]


setup(cmdclass={"build_py": BuildPyWithPth})
