"""Griffe extension of the API pages: the reST roles of the docstrings as links.

The docstrings cite other objects with Sphinx roles (``:class:`~centauro_gait.runs.X```,
``:func:`.budget.check_budget```, ``:mod:`...```); mkdocstrings' Google parser shows them as
literal text. This extension rewrites each role, before the docstring is parsed, into an
optional autorefs cross-reference: a link where the target is documented on the site, the
name in code font where it is not (no warning, so the strict build stays strict about the
references written in Markdown). ``~`` shows the last part only, as in Sphinx; a leading
``.`` is resolved against the object's package (``.budget`` in ``centauro_gait.walk.runner``:
``centauro_gait.walk.budget``).
"""

from __future__ import annotations

import re

from griffe import Extension, Object

ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|exc|obj|const):`(?P<target>[^`]+)`")


def _module_of(obj: Object) -> str:
    o = obj
    while not o.is_module:
        o = o.parent
    return o.path


def _resolve(target: str, obj: Object) -> tuple[str, str]:
    """(identifier, shown text) of a role's target as written in ``obj``'s docstring."""
    title = None
    m = re.fullmatch(r"(?P<title>.+?)\s*<(?P<t>[^>]+)>", target)  # :func:`text <target>`
    if m:
        title, target = m["title"], m["t"]
    short = target.startswith("~")
    target = target.lstrip("~")
    if target.startswith("."):
        module = _module_of(obj)
        package = module.rsplit(".", 1)[0] if not obj.is_package else module
        dots = len(target) - len(target.lstrip("."))
        base = package.rsplit(".", dots - 1)[0] if dots > 1 else package
        target = f"{base}.{target.lstrip('.')}"
    shown = title or (target.rsplit(".", 1)[-1] if short else target)
    return target, shown


class ReSTRoles(Extension):
    """Rewrite ``:role:`target``` into ``<autoref identifier=... optional>``."""

    def on_instance(self, *, obj: Object, **kwargs) -> None:
        if obj.docstring is None:
            return

        def link(m: re.Match) -> str:
            identifier, shown = _resolve(m["target"], obj)
            return f'<autoref identifier="{identifier}" optional><code>{shown}</code></autoref>'

        obj.docstring.value = ROLE.sub(link, obj.docstring.value)
