"""The reference site (Sphinx, docs/conf.py) builds with no warning, and it
documents every public name of granstab.__all__ and of the subpackages it
lists: each name's page entry, nothing missing, nothing extra."""

import pathlib
import subprocess
import sys
from types import ModuleType

import pytest

import granstab

ROOT = pathlib.Path(__file__).resolve().parents[1]
OBJECTS = ("py:module", "py:class", "py:function", "py:data", "py:exception")
# documented beyond granstab.__all__: the run file's reader the README and docs/files.md use
ALSO_DOCUMENTED = {"storage"}


@pytest.fixture(scope="module")
def inventory(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    r = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(ROOT / "docs"), str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0 and not r.stderr.strip(), r.stderr
    from sphinx.util.inventory import InventoryFile

    inv = InventoryFile.loads((out / "objects.inv").read_bytes(), uri="")
    return {name for role in OBJECTS for name in inv.data.get(role, {})}


def children(documented: set, module: str) -> set:
    """The documented names directly inside `module`."""
    depth = module.count(".") + 1
    return {n.rpartition(".")[2] for n in documented if n.startswith(module + ".") and n.count(".") == depth}


def public(module: ModuleType) -> tuple[set, bool]:
    """(public names, whether the module lists them in __all__); without
    __all__: the functions and classes the module defines."""
    names = getattr(module, "__all__", None)
    if names is not None:
        return {n for n in names if not n.startswith("_")}, True
    defined = {n for n, o in vars(module).items() if getattr(o, "__module__", None) == module.__name__}
    return {n for n in defined if not n.startswith("_")}, False


def test_every_public_name_is_on_the_site(inventory):
    subpackages = {n: getattr(granstab, n) for n in granstab.__all__ if isinstance(getattr(granstab, n), ModuleType)}
    assert subpackages, "granstab.__all__ lists its subpackages"
    assert children(inventory, "granstab") == set(granstab.__all__) | ALSO_DOCUMENTED
    for module in subpackages.values():
        assert module.__name__ in inventory, f"{module.__name__} has no section in docs/api.md"
        names, listed = public(module)
        documented = children(inventory, module.__name__)
        missing = names - documented
        assert not missing, f"{module.__name__}: not on the site: {sorted(missing)}"
        if listed:
            assert documented == names, f"{module.__name__}: on the site, not in __all__: {sorted(documented - names)}"
        assert not any(n.startswith("_") for n in documented)
