"""The tables of docs/ that the code can produce: topics, configuration parameters, metrics,
exit codes and input limits.

A generated table sits in a doc between two markers,

    <!-- generated:topics -->
    | topic | ... |
    <!-- /generated -->

and is rewritten from the code, never by hand:

    python -m suspension_sil.doc_tables --write     (from the repository root)

Without ``--write`` the command lists the tables that differ from the code and exits 1 if any
does (test/test_docs.py checks the same).
"""

import argparse
import re
import sys
from pathlib import Path

_BLOCK = re.compile(r"(<!-- generated:([a-z_]+) -->\n)(.*?)(<!-- /generated -->)", re.S)
FIX = "python -m suspension_sil.doc_tables --write"


def topics_table():
    from suspension_ros import topics
    return topics.table_markdown()


def metrics_table():
    from metrics.comfort import metric_table_markdown
    return metric_table_markdown()


def _parameters():
    """Every configuration parameter, in table order (the one place this module reads the schema)."""
    from suspension_config import schema
    return schema.parameters()


def parameters_table():
    """| key | type | unit | accepted | description |, one row per ``--set`` name; the optional
    ``model.<key>`` overrides and ``<controller>.<key>`` entries of a controller section collapse
    into one row each per section."""
    from suspension_config import schema
    from suspension_controller import registry
    from suspension_controller.settings import MODEL_PREFIX
    rows = ["| key | type | unit | accepted | description |", "|---|---|---|---|---|"]
    collapsed = set()

    def once(section, kind, row):
        if (section, kind) not in collapsed:
            collapsed.add((section, kind))
            rows.append(row)

    for p in _parameters():
        if p.section != schema.SHARED and p.key.startswith(MODEL_PREFIX):
            once(p.section, "model", f"| `{p.section}.{MODEL_PREFIX}<shared key>` | as the shared key | | as the shared "
                 "key | optional: this controller's own model of one shared key (default: the plant's) |")
            continue
        if p.section != schema.SHARED and p.optional and p.key.partition(".")[0] in registry.names():
            once(p.section, "scoped", f"| `{p.section}.<controller>.<key>` | as `{p.section}.<key>` | | as "
                 f"`{p.section}.<key>` | optional: a setting (or `model.*` override) of this section for one controller "
                 f"only, e.g. `{p.section}.{p.key}` (default: `{p.section}.<key>`) |")
            continue
        cells = (f"`{schema.qualified(p.section, p.key)}`", p.type, p.unit, p.range_text(), p.description)
        rows.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(rows)


def exit_codes_table():
    from .cli import EXIT_CODES
    return "\n".join(["| exit status | meaning |", "|---|---|"] + [f"| {code} | {text} |" for code, text in EXIT_CODES.items()])


def limits_table():
    """The bounds on inputs that are not a parameter's own range (those are in the parameters table)."""
    from suspension_config.loader import MAX_DEPTH, MAX_FILE_BYTES
    from suspension_config.scenario import MAX_TICKS
    from suspension_ros.launch import MAX_DOMAIN_ID

    from .commands.sweep import MAX_POINTS
    rows = [("`--duration`", f"at least `metrics.warmup` plus one control tick, at most {MAX_TICKS:,} control ticks"),
            ("`--domain-id`, `ROS_DOMAIN_ID`", f"0 to {MAX_DOMAIN_ID} (DDS ports 7400 + 250 domain + offsets stay "
                                                "below 65536)"),
            ("a parameter file", f"at most {MAX_FILE_BYTES // 1024} KiB, nesting at most {MAX_DEPTH} levels, no "
                                 "YAML aliases, UTF-8 text"),
            ("`sweep --seeds`, `--power-range` N, values", f"at most {MAX_POINTS}"),
            ("`--out`", "a folder this user can create and write (checked before any node starts), holding none of "
                        "the files the command writes there, unless `--force` (then only regular files are replaced)")]
    return "\n".join(["| input | accepted |", "|---|---|"] + [f"| {a} | {b} |" for a, b in rows])


TABLES = {"topics": topics_table, "parameters": parameters_table, "metrics": metrics_table,
          "exit_codes": exit_codes_table, "limits": limits_table}


def docs(root):
    """The Markdown files that may hold generated tables: README.md and docs/*.md."""
    root = Path(root)
    return [p for p in [root / "README.md", *sorted((root / "docs").glob("*.md"))] if p.exists()]


def render(text, source="doc"):
    """`text` with every generated table rewritten from the code; ValueError on an unknown name."""
    def table(match):
        name = match.group(2)
        if name not in TABLES:
            raise ValueError(f"{source}: unknown generated table {name!r}; known: {', '.join(TABLES)}")
        return f"{match.group(1)}{TABLES[name]()}\n{match.group(4)}"
    return _BLOCK.sub(table, text)


def tables_in(text):
    """Names of the generated tables in `text`, in order."""
    return [m.group(2) for m in _BLOCK.finditer(text)]


def stale(root):
    """[(doc path relative to root, table name)] of every generated table that differs from the code."""
    found = []
    for path in docs(root):
        text = path.read_text(encoding="utf-8")
        rel = path.relative_to(root).as_posix()
        found += [(rel, name) for (name, old), (_, new) in zip(_blocks(text), _blocks(render(text, rel)))
                  if old != new]
    return found


def _blocks(text):
    return [(m.group(2), m.group(3)) for m in _BLOCK.finditer(text)]


def write(root):
    """Rewrite every generated table under `root`; returns the docs that changed."""
    changed = []
    for path in docs(root):
        text = path.read_text(encoding="utf-8")
        fresh = render(text, path.relative_to(root).as_posix())
        if fresh != text:
            path.write_text(fresh, encoding="utf-8")
            changed.append(path.relative_to(root).as_posix())
    return changed


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m suspension_sil.doc_tables", description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help="rewrite the generated tables (default: only check)")
    ap.add_argument("--root", default=".", help="repository root holding README.md and docs/ (default: .)")
    args = ap.parse_args(argv)
    root = Path(args.root)
    if args.write:
        for rel in write(root):
            print(f"rewrote {rel}")
        return 0
    differ = stale(root)
    for rel, name in differ:
        print(f"{rel}: generated table {name!r} differs from the code; run `{FIX}`", file=sys.stderr)
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
