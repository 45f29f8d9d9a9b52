"""MIPLIB-style reference values (``.solu``): parse, format, read, write, and an instance's reference."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from cpscene.bench.files import atomic_write_text, instance_name
from cpscene.errors import InputError

SOLU_TAGS = ("=opt=", "=best=", "=inf=", "=unkn=", "=bestdual=")


@dataclass
class SoluEntry:
    name: str
    #: "opt", "best", "inf" or "unkn".
    kind: str
    value: float | None = None
    bestdual: float | None = None


def parse_solu(text: str, source: str = "solu") -> dict[str, SoluEntry]:
    """Parse MIPLIB-style lines ``=opt= NAME G``, ``=best= NAME G``, ``=inf= NAME``,
    ``=unkn= NAME``, ``=bestdual= NAME LB``; ``#`` starts a comment. Unknown tags, missing or
    non-finite values and contradicting lines are :class:`InputError` with the line number."""
    out: dict[str, SoluEntry] = {}
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        where = f"{source}:{lineno}"
        parts = line.split()
        tag = parts[0]
        if tag not in SOLU_TAGS:
            raise InputError(f"unknown tag {tag!r} (known: {', '.join(SOLU_TAGS)})", where)
        needs_value = tag in ("=opt=", "=best=", "=bestdual=")
        if len(parts) != (3 if needs_value else 2):
            form = f"{tag} NAME VALUE" if needs_value else f"{tag} NAME"
            raise InputError(f"expected '{form}', got {line!r}", where)
        name = parts[1]
        value: float | None = None
        if needs_value:
            try:
                value = float(parts[2])
            except ValueError:
                raise InputError(f"value {parts[2]!r} is not a number", where) from None
            if not math.isfinite(value):
                raise InputError(f"value {parts[2]!r} is not finite", where)
        entry = out.get(name)
        if tag == "=bestdual=":
            if entry is None:
                entry = out[name] = SoluEntry(name, "unkn")
            entry.bestdual = value
            continue
        kind = tag.strip("=")
        if entry is not None and entry.kind != "unkn":
            raise InputError(f"instance {name!r} has two primal lines ({entry.kind} and {kind})", where)
        if entry is None:
            out[name] = SoluEntry(name, kind, value)
        else:
            entry.kind, entry.value = kind, value
    for e in out.values():
        if e.kind == "inf" and e.bestdual is not None:
            raise InputError(f"instance {e.name!r} is infeasible but has a =bestdual= line", source)
    return out


def read_solu(path: str | Path) -> dict[str, SoluEntry]:
    from cpscene.io import read_user_text

    return parse_solu(read_user_text(path, "solu file"), str(Path(path)))


def format_solu(entries: Mapping[str, SoluEntry], header: Sequence[str] = ()) -> str:
    lines = [f"# {h}" if h else "#" for h in header]
    for name in sorted(entries):
        e = entries[name]
        if e.kind in ("opt", "best"):
            lines.append(f"={e.kind}= {name} {e.value!r}")
        else:
            lines.append(f"={e.kind}= {name}")
        if e.bestdual is not None:
            lines.append(f"=bestdual= {name} {e.bestdual!r}")
    return "\n".join(lines) + "\n"


def write_solu(path: str | Path, entries: Mapping[str, SoluEntry], header: Sequence[str] = ()) -> None:
    atomic_write_text(Path(path), format_solu(entries, header))


def reference_for(path: Path, solu: Mapping[str, SoluEntry] | None) -> tuple[SoluEntry | None, dict[str, str] | None]:
    """The instance's solu entry and the list choice its stored solution answers (from
    ``solutions/NAME.scene.json`` next to the solu file), when known."""
    name = instance_name(path)
    if solu is None or name not in solu:
        return None, None
    for parent in path.resolve().parents:
        sol = parent / "solutions" / f"{name}.scene.json"
        if sol.exists():
            data = json.loads(sol.read_text(encoding="utf-8"))
            return solu[name], {r["room_id"]: r["list_id"] for r in data["rooms"]}
    return solu[name], None


def default_solu(paths: Sequence[Path]) -> Path | None:
    for p in paths:
        for parent in p.resolve().parents:
            cand = parent / "cpscene.solu"
            if cand.exists():
                return cand
    return None
