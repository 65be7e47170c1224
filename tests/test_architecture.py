"""docs/architecture.md matches the tree: every package listed, every import between packages
one its table allows (imports inside functions included), no module over 500 lines, no function
over 80 lines, no private name imported from another module, and every module's docstring
opening with the one job it does."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "fuzzy_foaic"
FREE = {"__init__", "__main__"}
"""Top-level modules that may import anything (re-exports, the entry)."""


def _allowed() -> dict[str, set[str]]:
    text = (ROOT / "docs" / "architecture.md").read_text()
    rows = re.findall(r"^\| `([a-z_]+)` \| [^|]+ \|([^|\n]*)\|$", text, flags=re.M)
    return {name: set(re.findall(r"`([a-z_]+)`", allowed)) for name, allowed in rows}


def _unit(path: Path) -> str:
    """The package (or top-level module) a file belongs to."""
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _sources() -> list[Path]:
    return [p for p in PACKAGE.rglob("*.py") if not {"models", "scenarios"} & set(p.relative_to(PACKAGE).parts)]


def _imports(path: Path) -> set[str]:
    """The ``fuzzy_foaic`` units a file imports, absolute or relative, anywhere in it."""
    rel = path.relative_to(PACKAGE).with_suffix("")
    module = ["fuzzy_foaic", *rel.parts]
    package = module if path.name == "__init__.py" else module[:-1]
    if path.name == "__init__.py":
        package = module[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                targets = [".".join(base + ([node.module] if node.module else []))]
                if not node.module:
                    targets = [".".join(base + [alias.name]) for alias in node.names]
            else:
                targets = [node.module or ""]
        elif isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        else:
            continue
        for target in targets:
            parts = target.split(".")
            if parts[0] == "fuzzy_foaic" and len(parts) > 1:
                out.add(parts[1])
    return out


def test_every_package_is_listed_and_imports_only_what_its_row_allows():
    allowed = _allowed()
    units = {_unit(p) for p in _sources()} - FREE
    assert units == set(allowed), f"listed but absent: {set(allowed) - units}; present but not listed: {units - set(allowed)}"
    wrong = []
    present = units | FREE
    for path in _sources():
        unit = _unit(path)
        if unit in FREE:
            continue
        for target in {t for t in _imports(path) if t in present} - {unit}:  # else a name of the root (__version__)
            if target not in allowed[unit]:
                wrong.append(f"{path.relative_to(ROOT)} imports fuzzy_foaic.{target}")
    assert not wrong, "imports docs/architecture.md does not allow:\n" + "\n".join(sorted(wrong))


def test_the_rule_can_fail():
    """The parser sees the relative imports it must judge (one that the table forbids is found)."""
    plants = _imports(PACKAGE / "plants" / "plant_batch.py")
    assert "scenario" in plants and "plants" in plants
    assert "bench" not in _allowed()["plants"] and "plants" in _allowed()["bench"]


def test_modules_are_short_and_say_their_job():
    long = [f"{p.relative_to(ROOT)}: {n} lines" for p in _sources() if (n := len(p.read_text().splitlines())) > 500]
    assert not long, long
    silent = [str(p.relative_to(ROOT)) for p in _sources() if not ast.get_docstring(ast.parse(p.read_text()))]
    assert not silent, f"modules without a docstring saying their job: {silent}"


def _module_imports(path: Path) -> set[str]:
    """The ``fuzzy_foaic`` modules a file imports, at its top level or inside a function."""
    rel = path.relative_to(PACKAGE).with_suffix("")
    module = ["fuzzy_foaic", *rel.parts]
    package = module[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            head = base + (node.module.split(".") if node.module else [])
            targets = [".".join(head)] + [".".join([*head, alias.name]) for alias in node.names]
        elif isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        else:
            continue
        out.update(t for t in targets if t.startswith("fuzzy_foaic"))
    return out


def test_no_import_cycle_between_modules():
    """The imports between the package's modules (inside functions too) form no cycle; a
    package's ``__init__`` re-exporting its own modules, and the root's, apart."""
    names = {}
    for p in _sources():
        rel = p.relative_to(PACKAGE).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        names[".".join(["fuzzy_foaic", *parts])] = p
    graph = {}
    for name, path in names.items():
        if name == "fuzzy_foaic":  # the root re-exports lazily; nothing imports it but for metadata
            graph[name] = set()
            continue
        deps = {t for t in _module_imports(path) if t in names and t not in (name, "fuzzy_foaic")}
        if path.name == "__init__.py":
            deps = {t for t in deps if not t.startswith(name + ".")}
        graph[name] = {d for d in deps if not (names[d].name == "__init__.py" and name.startswith(d + "."))}
    state: dict[str, int] = {}

    def visit(node, trail):
        state[node] = 1
        for dep in graph[node]:
            if state.get(dep) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*trail[trail.index(dep):], dep]))
            if dep not in state:
                visit(dep, [*trail, dep])
        state[node] = 2

    for node in graph:
        if node not in state:
            visit(node, [node])


PRIVATE_READS_ALLOWED = {
    ("bench/pool.py", "_exit"): "os._exit: the standard library's exit without clean-up, for a worker whose parent died",
    ("tune/tuner.py", "_trial_id"): "Optuna's trial number within its storage, which its public API does not give",
    ("plants/warp_model.py", "_is_batched"): "Warp's flag that marks an array as one value per world",
}
"""The private attributes a module may read on an object other than ``self``/``cls``/``super()``, each
with its reason (at most 15)."""


def _private_reads(path: Path) -> set[str]:
    """The private attributes (``_name``, not dunders) a file reads or writes on objects other than
    ``self``, ``cls`` and ``super()``."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.Attribute) or not node.attr.startswith("_") or node.attr.startswith("__"):
            continue
        owner = node.value
        if isinstance(owner, ast.Name) and owner.id in ("self", "cls"):
            continue
        if isinstance(owner, ast.Call) and isinstance(owner.func, ast.Name) and owner.func.id == "super":
            continue
        out.add(node.attr)
    return out


def test_no_module_reads_another_objects_private_attributes():
    """A class's private state is its own: other code uses its public views. The exceptions are
    listed above with their reasons, and there are few."""
    assert len(PRIVATE_READS_ALLOWED) <= 15
    found = {}
    for path in _sources():
        rel = path.relative_to(PACKAGE).as_posix()
        for attr in _private_reads(path):
            if (rel, attr) not in PRIVATE_READS_ALLOWED:
                found.setdefault(rel, []).append(attr)
    assert not found, f"private attributes read on other objects: {found}"
    # every exception still exists (a stale one would hide a new read of the same name)
    stale = [key for key in PRIVATE_READS_ALLOWED if key[1] not in _private_reads(PACKAGE / key[0])]
    assert not stale, f"listed exceptions no longer needed: {stale}"


def test_the_private_attribute_rule_can_fail(tmp_path):
    source = tmp_path / "m.py"
    source.write_text("class A:\n    def f(self, other):\n        return self._x + other._y + super()._z\n")
    assert _private_reads(source) == {"_y"}


FUNCTION_LINES_MAX = 80
PARALLEL = "being split in a parallel change"
LONG_FUNCTIONS_ALLOWED: dict[tuple[str, str], str] = {}
"""Functions allowed over :data:`FUNCTION_LINES_MAX` lines, each with its reason (an entry whose
reason is :data:`PARALLEL` is not checked for staleness)."""


def _long_functions(path: Path) -> dict[str, int]:
    """The functions and methods of a file (nested ones too) over the limit, by name: their lines."""
    out = {}
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            lines = node.end_lineno - node.lineno + 1
            if lines > FUNCTION_LINES_MAX:
                out[node.name] = lines
    return out


def test_functions_are_at_most_80_lines():
    found = [
        f"{path.relative_to(PACKAGE).as_posix()}: {name} ({lines} lines)"
        for path in _sources()
        for name, lines in _long_functions(path).items()
        if (path.relative_to(PACKAGE).as_posix(), name) not in LONG_FUNCTIONS_ALLOWED
    ]
    assert not found, f"functions over {FUNCTION_LINES_MAX} lines: {found}"
    stale = [
        key
        for key, why in LONG_FUNCTIONS_ALLOWED.items()
        if why != PARALLEL and key[1] not in _long_functions(PACKAGE / key[0])
    ]
    assert not stale, f"listed long functions no longer long: {stale}"


def test_the_function_length_rule_can_fail(tmp_path):
    source = tmp_path / "m.py"
    body = "".join(f"        x{i} = {i}\n" for i in range(FUNCTION_LINES_MAX))
    source.write_text(f"def short():\n    pass\n\n\nclass A:\n    def long(self):\n{body}")
    assert _long_functions(source) == {"long": FUNCTION_LINES_MAX + 1}


PRIVATE_IMPORTS_ALLOWED: dict[tuple[str, str], str] = {}
"""``(file, name)``: a private name (``_x``) a module may import from another module, with its reason."""


def _private_imports(path: Path, text: str | None = None) -> set[str]:
    """The private names (``_x``, not dunders, not modules such as ``fuzzy_foaic._check``) a file
    (its ``text``, by default read from ``path``) imports from other ``fuzzy_foaic`` modules
    (relative imports included), anywhere in it."""
    rel = path.relative_to(PACKAGE).with_suffix("")
    package = list(rel.parts[:-1])
    out = set()
    for node in ast.walk(ast.parse(path.read_text() if text is None else text)):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            base = package[: len(package) - node.level + 1]
        elif (node.module or "").split(".")[0] == "fuzzy_foaic":
            base = []
        else:
            continue  # another package's names (os._exit is read as an attribute, listed above)
        head = base + [p for p in (node.module or "").split(".") if p and p != "fuzzy_foaic"]
        for alias in node.names:
            if not alias.name.startswith("_") or alias.name.startswith("__"):
                continue
            target = PACKAGE.joinpath(*head, alias.name)
            if target.with_suffix(".py").is_file() or (target / "__init__.py").is_file():
                continue  # a private module of the package (the root's _check, _options, ...)
            out.add(alias.name)
    return out


def test_no_private_name_is_imported_across_modules():
    """A module's ``_x`` names are its own: another module imports only public names (a name that
    is a module's real interface is public). The exceptions are listed with their reasons."""
    found = {}
    for path in _sources():
        rel = path.relative_to(PACKAGE).as_posix()
        for name in _private_imports(path):
            if (rel, name) not in PRIVATE_IMPORTS_ALLOWED:
                found.setdefault(rel, []).append(name)
    assert not found, f"private names imported from another module: {found}"
    stale = [
        key
        for key, why in PRIVATE_IMPORTS_ALLOWED.items()
        if why != PARALLEL and key[1] not in _private_imports(PACKAGE / key[0])
    ]
    assert not stale, f"listed private imports no longer made: {stale}"


def test_the_private_import_rule_can_fail():
    """A relative and an absolute import of a private name are found; a private module is not."""
    text = "from .construct import _hidden, public\nfrom fuzzy_foaic.bench.metrics import _other\nfrom .. import _check\n"
    assert _private_imports(PACKAGE / "bench" / "loop.py", text) == {"_hidden", "_other"}


RE_EXPORTS_ALLOWED = {
    "bench/batch.py": "the plants' backend names for the layers above the bench, which may not import plants",
}
"""Modules (other than a package's ``__init__``) that import names only to pass them on, with the reason."""


def _re_exports(path: Path) -> list[str]:
    """The lines of a file that import a name unused there (marked for the linter: ``noqa: F401``)."""
    return [line.strip() for line in path.read_text().splitlines() if "import" in line and "noqa: F401" in line]


def test_no_module_passes_on_names_it_does_not_use():
    """A name is imported from the module that defines it, not from one that re-exports it (a
    package's ``__init__`` aside, and the exceptions listed with their reasons)."""
    found = {
        rel: lines
        for path in _sources()
        if path.name != "__init__.py"
        and (rel := path.relative_to(PACKAGE).as_posix()) not in RE_EXPORTS_ALLOWED
        and (lines := _re_exports(path))
    }
    assert not found, f"names imported to be passed on: {found}"
    stale = [rel for rel in RE_EXPORTS_ALLOWED if not _re_exports(PACKAGE / rel)]
    assert not stale, f"listed re-exports no longer made: {stale}"


def _compiled_cross_module_names(path: Path, text: str | None = None) -> set[str]:
    """The names imported from other ``fuzzy_foaic`` modules that a numba-compiled function of a file
    (its ``text``, by default read from ``path``) reads: ``@njit`` functions and ``name = njit(...)(f)``."""
    tree = ast.parse(path.read_text() if text is None else text)
    imported = {
        alias.asname or alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("fuzzy_foaic"))
        for alias in node.names
    }
    defs = {node.name: node for node in tree.body if isinstance(node, ast.FunctionDef)}

    def njit_call(node) -> bool:
        call = node.func if isinstance(node, ast.Call) and isinstance(node.func, ast.Call) else node
        return isinstance(call, ast.Call) and isinstance(call.func, ast.Name) and call.func.id == "njit"

    compiled = [d for d in defs.values() if any(njit_call(dec) or getattr(dec, "id", "") == "njit" for dec in d.decorator_list)]
    found = set()
    for node in tree.body:  # name = njit(...)(f): f's own body is compiled
        if isinstance(node, ast.Assign) and njit_call(node.value) and isinstance(node.value, ast.Call):
            wrapped = node.value.args[0] if node.value.args else None
            if isinstance(wrapped, ast.Name) and wrapped.id in imported:
                found.add(wrapped.id)  # another module's function compiled here: its source is elsewhere
            elif isinstance(wrapped, ast.Name) and wrapped.id in defs:
                compiled.append(defs[wrapped.id])
    return found | {n.id for d in compiled for n in ast.walk(d) if isinstance(n, ast.Name) and n.id in imported}


def test_a_compiled_function_reads_nothing_compiled_in_another_module():
    """numba's cache (``cache=True``) renews a compiled function when its own file changes, not when a
    file it read a function or a constant from does: a compiled loop that called another module's
    compiled function would keep running the old copy of it after an edit there (and the single run
    the new one). So a compiled function reads only its own module's compiled functions and constants."""
    found = {path.relative_to(PACKAGE).as_posix(): names for path in _sources() if (names := _compiled_cross_module_names(path))}
    assert not found, f"compiled functions reading another module's names: {found}"


def test_the_compiled_cross_module_rule_can_fail():
    """A compiled loop calling an imported compiled function, and a compiled copy of an imported
    function, are found; a module-local call is not."""
    text = (
        "from numba import njit\nfrom .wrist import pressing_force\nfrom .stops import period_checks\n"
        "@njit(cache=True)\ndef local(x):\n    return x\n"
        "@njit(cache=True)\ndef rows(a):\n    return pressing_force(a) + local(a)\n"
    )
    assert _compiled_cross_module_names(PACKAGE / "plants" / "x.py", text) == {"pressing_force"}
    copied = "from numba import njit\nfrom .stops import period_checks\n_checks = njit(cache=True)(period_checks)\n"
    assert _compiled_cross_module_names(PACKAGE / "bench" / "x.py", copied) == {"period_checks"}
