"""Make the source tree importable as ``wormfield`` without installing it, for a machine
that cannot install (the device check, ``tools/gpu_check.sh``).

pyproject.toml maps the subpackages to top-level folders (``fields/`` is
``wormfield.fields``); an install or an editable install knows that map, Python on its
own does not. This puts a link inside ``wormfield/`` for each subpackage, so that with
the repository's root on the path every ``wormfield.*`` import finds its folder.

    python tools/link_subpackages.py [ROOT]      # ROOT: the repository, default here
"""

import os
import sys
import tomllib


def link_subpackages(root: str) -> list[str]:
    """Links made (relative to ``root``); a link or folder already there is kept."""
    with open(os.path.join(root, "pyproject.toml"), "rb") as fh:
        folders = tomllib.load(fh)["tool"]["setuptools"]["package-dir"]
    made = []
    for package, folder in folders.items():
        parent, _, name = package.rpartition(".")
        if not parent:
            continue  # the top package, wormfield/ itself
        link = os.path.join(*parent.split("."), name)
        if not os.path.lexists(os.path.join(root, link)):
            os.symlink(os.path.relpath(folder, os.path.dirname(link)), os.path.join(root, link))
            made.append(link)
    return made


if __name__ == "__main__":
    for link in link_subpackages(sys.argv[1] if len(sys.argv) > 1 else "."):
        print(f"linked {link}")
