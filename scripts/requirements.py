"""Prints the third-party requirements of pyproject.toml, one per line.

    python scripts/requirements.py            # the runtime dependencies
    python scripts/requirements.py test bench # plus those extras

scripts/setup.sh installs these the ordinary way (each in its own build environment, so a
package that only ships a source distribution builds with current setuptools), then builds
dualasm itself without isolation to keep build/py incremental.
"""

import sys
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    sys.exit("scripts/requirements.py needs Python >= 3.11 (tomllib); set PYTHON=python3.11")


def requirements(extras: list[str]) -> list[str]:
    pyproject = Path(__file__).resolve().parent.parent / "pyproject.toml"
    project = tomllib.loads(pyproject.read_text())["project"]
    optional = project.get("optional-dependencies", {})
    unknown = [e for e in extras if e not in optional]
    if unknown:
        sys.exit(f"{pyproject}: no extra {unknown} in [project.optional-dependencies]")
    out = list(project.get("dependencies", []))
    for extra in extras:
        out += [r for r in optional[extra] if r not in out]
    return out


if __name__ == "__main__":
    print("\n".join(requirements(sys.argv[1:])))
