"""Find a package's executable the way `ros2 run` does: ament index -> <prefix>/lib/<pkg>/<exe>."""
from __future__ import annotations

import os

from ament_index_python.packages import PackageNotFoundError, get_package_prefix


class ExecutableError(LookupError):
    """The package or executable is not installed; the message says which."""


def package_prefix(package: str) -> str:
    try:
        return get_package_prefix(package)
    except (PackageNotFoundError, ValueError):
        raise ExecutableError(f"Package '{package}' not found") from None
    except OSError:
        raise ExecutableError(f"Package '{package}' not found: AMENT_PREFIX_PATH is not set "
                              "(source ros2_ws/install/setup.bash)") from None


def executables(package: str) -> list[str]:
    directory = os.path.join(package_prefix(package), "lib", package)
    if not os.path.isdir(directory):
        return []
    return sorted(f for f in os.listdir(directory)
                  if os.access(os.path.join(directory, f), os.X_OK) and not f.startswith("."))


def find_executable(package: str, executable: str) -> str:
    path = os.path.join(package_prefix(package), "lib", package, executable)
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        raise ExecutableError("No executable found")
    return path
