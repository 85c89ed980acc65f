"""MkDocs hooks: pages generated from the code and pages kept beside it, so the site cannot drift.

- ``<!-- scenario-keys -->`` in a page becomes the table of every scenario-file key with its
  type, default, unit and limits, read from the config dataclasses (:func:`aavsim.config.key_reference`).
- ``benchmarks/results/*.md`` (and the pictures they show) appear under ``results/``, the
  models' READMEs under ``models/``, and ``CHANGELOG.md`` as ``changelog.md``: each the file in
  the repository, not a copy.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[1]
MARKER = "<!-- scenario-keys -->"


def _keys_table() -> str:
    from aavsim.config import key_reference

    rows = ["| key | type | default | unit | allowed | what |", "| --- | --- | --- | --- | --- | --- |"]
    for k in key_reference():
        cells = [f"`{k.key}`", k.type.replace("|", "or"), f"`{k.default}`", k.unit, k.allowed, k.doc]
        rows.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(rows)


def on_files(files: Files, config: Any) -> Files:
    results = ROOT / "benchmarks" / "results"
    for path in sorted(results.iterdir()):
        if path.suffix in (".md", ".png", ".csv"):
            files.append(File.generated(config, f"results/{path.name}", abs_src_path=str(path)))
    for model in ("aav", "victim"):
        readme = ROOT / "models" / model / "README.md"
        files.append(File.generated(config, f"models/{model}.md", abs_src_path=str(readme)))
        for png in sorted((ROOT / "models" / model).glob("*.png")):
            files.append(File.generated(config, f"models/{png.name}", abs_src_path=str(png)))
    files.append(File.generated(config, "changelog.md", abs_src_path=str(ROOT / "CHANGELOG.md")))
    return files


#: Links written for the repository's folders, as the site lays the same files out.
REPO_LINKS = {
    "models/": (("../../benchmarks/results/", "../results/"), ("../../docs/", "../"),
                ("../../README.md", "../index.md")),
    "results/": (("../../README.md", "../index.md"), ("../../docs/", "../"),
                 ("../../models/aav/README.md", "../models/aav.md"),
                 ("../../models/victim/README.md", "../models/victim.md")),
}


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    if MARKER in markdown:
        markdown = markdown.replace(MARKER, _keys_table())
    for folder, pairs in REPO_LINKS.items():
        if page.file.src_uri.startswith(folder):
            for old, new in pairs:
                markdown = markdown.replace(f"]({old}", f"]({new}")
    return markdown
