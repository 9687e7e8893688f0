"""Griffe extension of lcw's API reference: the Sphinx markup of lcw's docstrings, rendered by mkdocstrings.

lcw's docstrings are Google style (``Args:``, ``Attributes:``, ``Returns:``) with Sphinx roles for
cross-references. mkdocstrings reads Google style but not the roles; this extension rewrites them when Griffe
has loaded the package, before any docstring is parsed, without editing the code:

- ``:class:`lcw.x.Y``` (also ``:func:``, ``:meth:``, ``:mod:``, ``:attr:``, ``:data:``, ``:exc:``,
  ``:obj:``, ``:const:``, with or without ``py:``) becomes a link to the object's entry in the reference, as
  an optional cross-reference of mkdocs-autorefs: a target that the reference does not render (a private
  name, another package's object) is shown as code, without a warning. A name is resolved as Sphinx resolves
  it: absolute (``lcw.model.Walker``), or relative to the object that holds the docstring, its class and its
  module (a sibling method, a name the module imports). ``~`` shows the last component only, ``!`` never
  links, ``title <target>`` shows the title.
- An RST literal-block marker (a paragraph ending in ``::``) becomes ``:`` (or goes, when it stands alone),
  the indented block after it being already a Markdown code block.
- ``a, b, c: description`` in ``Args:`` documents several parameters at once. Griffe's Google parser takes
  it for one parameter named "a, b, c" and warns that it is not in the signature; this extension checks
  instead that each of the names is a parameter (warning otherwise) and silences Griffe's two messages for
  such an entry only.

Load it in ``mkdocs.yml``, under the Python handler's options: ``extensions: [docs/_ext/sphinx_roles.py]``.
"""

from __future__ import annotations

import html
import logging
import re

import griffe

ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|data|exc|obj|const):`(?P<body>[^`]+)`")
TITLED = re.compile(r"^(?P<title>.*?)\s*<(?P<target>[^<>]+)>$")
LITERAL = re.compile(r"(?m)^(?P<text>.*?)(?P<space>[ \t]?)::$(?=\n[ \t]*\n)")
SECTION = re.compile(r"^(?P<indent>\s*)(?:Args|Arguments|Parameters):\s*$")
COMBINED = re.compile(r"^(?P<names>[\w*]+(?:\s*,\s*[\w*]+)+)\s*(?:\([^)]*\))?:\s")
GRIFFE_COMBINED = re.compile(r"(?:Parameter|No type or annotation for parameter) '[^']*,[^']*'")

log = logging.getLogger("mkdocs.plugins.griffe")


class _CombinedNames(logging.Filter):
    """Drop Griffe's warnings about an ``a, b: ...`` entry: :class:`SphinxRoles` checks such entries."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not GRIFFE_COMBINED.search(record.getMessage())


def _lookup(scope: griffe.Object, parts: list[str]) -> griffe.Object | None:
    """The object ``parts`` names from ``scope`` (aliases followed), or None."""
    obj: griffe.Object = scope
    for part in parts:
        try:
            member = obj.members[part]
        except (KeyError, AttributeError):
            return None
        try:
            obj = member.final_target if member.is_alias else member
        except (griffe.AliasResolutionError, griffe.CyclicAliasError):
            return None
    return obj


def resolve(name: str, holder: griffe.Object, package: griffe.Module) -> str | None:
    """The canonical path of the object a role names from the docstring of ``holder``, or None.

    Args:
        name: the role's target, e.g. ``lcw.model.Walker``, ``Walker``, ``Walker.impact``, ``.impact``.
        holder: the object whose docstring holds the role.
        package: the loaded package (its absolute names start with its name).
    """
    parts = [p for p in name.removesuffix("()").lstrip(".").split(".") if p]
    if not parts:
        return None
    if parts[0] == package.name:
        return _entry(_lookup(package, parts[1:]))
    scope: griffe.Object | None = holder
    while scope is not None:
        found = _lookup(scope, parts)
        if found is not None:
            return _entry(found)
        scope = scope.parent
    return None


def _entry(obj: griffe.Object | None) -> str | None:
    """The path of the reference's entry for ``obj``: its own, or for an attribute without a docstring of its
    own (a field documented in its class's ``Attributes:``), its class's."""
    if obj is None:
        return None
    while obj.is_attribute and obj.docstring is None and obj.parent is not None and obj.parent.is_class:
        obj = obj.parent
    return obj.path


def rewrite_roles(text: str, holder: griffe.Object, package: griffe.Module) -> str:
    """``text`` with its Sphinx roles as optional cross-references (or code) and its ``::`` markers gone."""

    def role(match: re.Match) -> str:
        body = match["body"].strip()
        link = not body.startswith("!")
        body = body.lstrip("!")
        titled = TITLED.match(body)
        if titled:
            title, target = titled["title"], titled["target"]
        elif body.startswith("~"):
            target = body[1:]
            title = target.removesuffix("()").split(".")[-1] + ("()" if target.endswith("()") else "")
        else:
            title = target = body
        code = f"<code>{html.escape(title)}</code>"
        path = resolve(target, holder, package) if link else None
        if path is None:
            return code
        return f'<autoref identifier="{html.escape(path)}" optional>{code}</autoref>'

    text = ROLE.sub(role, text)
    return LITERAL.sub(lambda m: m["text"] + ("" if m["space"] or not m["text"] else ":"), text)


def _parameter_names(obj: griffe.Object) -> set[str] | None:
    """The names an ``Args:`` section of ``obj``'s docstring may document (None: not checked)."""
    if obj.is_function:
        return {p.name for p in obj.parameters}
    if obj.is_class:
        init = obj.members.get("__init__")
        if init is not None and init.is_function:
            return {p.name for p in init.parameters}
        return set(obj.attributes)
    return None


def check_combined(obj: griffe.Object) -> None:
    """Warn, naming the file and line, for a name of an ``a, b: ...`` entry that is not a parameter."""
    names = _parameter_names(obj)
    if names is None or obj.docstring is None:
        return
    section_indent = None
    for offset, line in enumerate(obj.docstring.value.splitlines()):
        header = SECTION.match(line)
        if header:
            section_indent = len(header["indent"])
            continue
        if section_indent is None or not line.strip():
            continue
        indent = len(line) - len(line.lstrip())
        if indent <= section_indent:
            section_indent = None
            continue
        entry = COMBINED.match(line.strip())
        if entry and indent == section_indent + 4:
            for name in (n.strip().lstrip("*") for n in entry["names"].split(",")):
                if name not in names:
                    lineno = (obj.docstring.lineno or 0) + offset
                    log.warning(
                        "griffe: %s:%d: parameter '%s' of '%s' is not in the signature",
                        obj.docstring.parent.filepath if obj.docstring.parent else obj.path,
                        lineno,
                        name,
                        entry["names"],
                    )


def _exports_as_links(package: griffe.Module) -> None:
    """Render each name a package re-exports from its own modules once, where it is defined.

    The name stays importable from the package and its links resolve; the package's docstring ends with the
    list of the names, linked to their entries.
    """
    for module in _packages(package):
        exported = []
        for name, member in module.members.items():
            if not member.is_alias or not member.is_public:
                continue
            try:
                target = member.final_target
            except (griffe.AliasResolutionError, griffe.CyclicAliasError):
                continue
            if target.path.split(".")[0] != package.name or target.is_module:
                continue
            member.public = False
            exported.append((name, target.path))
        if exported and module.docstring is not None:
            names = ", ".join(
                f'<autoref identifier="{path}" optional><code>{name}</code></autoref>'
                for name, path in exported
            )
            module.docstring.value += f"\n\nExported by this package: {names}."


def _packages(package: griffe.Module) -> list[griffe.Module]:
    """``package`` and every subpackage in it."""
    found, stack = [], [package]
    while stack:
        module = stack.pop()
        if module.is_package or module.is_subpackage:
            found.append(module)
        stack.extend(m for m in module.modules.values() if not m.is_alias)
    return found


class SphinxRoles(griffe.Extension):
    """Rewrite the Sphinx roles and literal markers of every docstring of the loaded package."""

    def __init__(self) -> None:
        super().__init__()
        for logger in (log, logging.getLogger("griffe")):
            if not any(isinstance(f, _CombinedNames) for f in logger.filters):
                logger.addFilter(_CombinedNames())

    def on_package(self, *, pkg: griffe.Module, **kwargs: object) -> None:
        _exports_as_links(pkg)
        seen: set[int] = set()
        stack: list[griffe.Object] = [pkg]
        while stack:
            obj = stack.pop()
            if id(obj) in seen:
                continue
            seen.add(id(obj))
            if obj.docstring is not None:
                check_combined(obj)
                obj.docstring.value = rewrite_roles(obj.docstring.value, obj, pkg)
            stack.extend(m for m in obj.members.values() if not m.is_alias)
