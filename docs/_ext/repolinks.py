"""Sphinx extension: Markdown links to files of the repository that are not pages of the docs (results folders,
CSVs, configs) become their repository path, checked: a link to a path that does not exist stays a warning,
so ``sphinx-build -W`` fails on it."""

from __future__ import annotations

from pathlib import Path

from docutils import nodes
from sphinx import addnodes
from sphinx.transforms.post_transforms import SphinxPostTransform

ROOT = Path(__file__).resolve().parents[2]


def repo_path(node) -> Path | None:
    """The existing repository file or folder a MyST link ``node`` points to (relative to its source), or None."""
    if node.get("reftype") != "myst":
        return None
    target = node.get("reftarget", "").split("#")[0]
    source = node.source or node.document.get("source", "")
    if not target or not source:
        return None
    for base in (Path(source).parent, ROOT):
        path = (base / target).resolve()
        if path.exists() and ROOT in path.parents:
            return path
    return None


class RepositoryLinks(SphinxPostTransform):
    """Before MyST resolves its links (priority 9): a link to an existing repository path becomes that path."""

    default_priority = 8

    def run(self, **kwargs) -> None:
        for node in list(self.document.findall(addnodes.pending_xref)):
            path = repo_path(node)
            if path is None:
                continue
            rel = path.relative_to(ROOT).as_posix() + ("/" if path.is_dir() else "")
            text = node.astext()
            if text.strip("`/ ") == rel.strip("/") or text.strip("`/ ") == path.name:
                node.replace_self(nodes.literal(rel, rel))
            else:
                node.replace_self(
                    nodes.inline("", "", nodes.Text(f"{text} ("), nodes.literal(rel, rel), nodes.Text(")"))
                )


def setup(app):
    app.add_post_transform(RepositoryLinks)
    return {"parallel_read_safe": True}
