"""Residence-level coherence (G4): the strength of "the same category shares an instance family
across the rooms of one house", derived from the packaged corpus.

An *instance family* is one asset geometry offered in several default materials: the catalog id
without its last ``_<n>`` when what is left still ends in ``_<n>`` (``Chair_210_3`` and
``Chair_210_1`` are family ``Chair_210``; ``Floor_Lamp_16`` is its own family).

The RoboTHOR apartments of the corpus are several zones (bedroom, living, dining, study) furnished
together in one space. Over every pair of objects of one category, the share of pairs that use
the same asset family is higher within one apartment than between apartments; the strength of
G4 is the log of that ratio (nats per extra family, the unit of the G2 costs):
``python -c "from cpscene.coherence import family_sharing; print(family_sharing())"``.
"""

from __future__ import annotations

import itertools
import math
import re
from functools import lru_cache

_VARIANT = re.compile(r"^(.*_\d+)_\d+$")


def instance_family(instance_id: str) -> str:
    """The family of a catalog instance id (see the module docstring)."""
    m = _VARIANT.match(instance_id)
    return m.group(1) if m else instance_id


@lru_cache(maxsize=1)
def family_sharing() -> dict[str, float]:
    """Same-category object pairs of the RoboTHOR apartments: how many share an asset family
    within one furnishing of an apartment (``within``, ``within_pairs``), between different
    apartments (``across``, ``across_pairs``), and the strength ``ln(p_within / p_across)``."""
    from cpscene.corpus import load_corpus

    objs = [(d.id.split("_")[1] if "_" in d.id else d.id, d.id, o.category, instance_family(o.asset_id))
            for d in load_corpus() if d.source == "robothor" for o in d.objects if o.asset_id]
    w = [0, 0]
    a = [0, 0]
    for (apt1, doc1, c1, f1), (apt2, doc2, c2, f2) in itertools.combinations(objs, 2):
        if c1 != c2:
            continue
        if doc1 == doc2:
            w[0] += f1 == f2
            w[1] += 1
        elif apt1 != apt2:
            a[0] += f1 == f2
            a[1] += 1
    pw = w[0] / w[1] if w[1] else 0.0
    pa = a[0] / a[1] if a[1] else 0.0
    strength = max(0.0, math.log(pw / pa)) if pw > 0 and pa > 0 else 0.0
    return {"within": pw, "within_pairs": float(w[1]), "across": pa, "across_pairs": float(a[1]), "strength": strength}


def family_strength() -> float:
    """The data-derived G4 strength (nats per extra family)."""
    return family_sharing()["strength"]


__all__ = ["family_sharing", "family_strength", "instance_family"]
