"""How a result file names the files a run read: the same on every machine.

A result (``evaluation.json``, ``school.json``, ``lap_seeds.json``, a demo's
summary) records the tank files, the tank folder and the Q-table its runs
used. The absolute path a file was read from names the checkout, virtual
environment or colcon install of the machine that ran it
(``/tmp/.../aifi_sim/aifi_sim/tanks/matrix``): in a committed result that is
a path no user's clone has, and two clones running the same command would
record different results.
"""

import importlib.util
from pathlib import Path, PurePosixPath

# The project's packages, whose shipped files (tanks, the border Q-table) a run may read.
PACKAGES = ('aifi_msgs_py', 'aifi_sim', 'aifi_swim_patterns', 'aifi_behaviours',
            'aifi_cognitive', 'aifi_learning')


def _package_dir(name):
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(next(iter(spec.submodule_search_locations))).resolve()


def recorded_path(path):
    """``path`` as a result records it.

    A file or folder shipped in one of the project's packages is named by its
    place in the repository (``aifi_sim/aifi_sim/tanks/matrix/posts.yaml``),
    whether it was read from a clone, a virtual environment or a colcon
    install. Any other path under the working directory is named relative to
    it; a path elsewhere is kept as given (the user's own file, where the user
    put it). ``None`` stays ``None``.
    """
    if path is None:
        return None
    given = Path(path).expanduser()
    resolved = given.resolve()
    for name in PACKAGES:
        package = _package_dir(name)
        if package is None:
            continue
        try:
            inside = resolved.relative_to(package)
        except ValueError:
            continue
        return str(PurePosixPath(name, name, *inside.parts))
    try:
        return str(resolved.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)
