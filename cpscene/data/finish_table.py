"""The curated finish library and the THOR-material-name -> finish keyword rules.

Nothing here is measured: the procthor wheel holds no textures or colours. Every finish is a
Munsell notation chosen by hand for the finish's name; ``cpscene.data.build`` converts it with
colour-science (Munsell -> xyY (illuminant C) -> XYZ -> sRGB (D65, CAT02), clipped to [0, 1];
HSV via colorsys; CIELAB D65).
"""

from __future__ import annotations

import colorsys
import re

import numpy as np

#: (finish name, tone family, Munsell notation) per material class; the first is the default.
FINISH_LIBRARY: dict[str, tuple[tuple[str, str, str], ...]] = {
    "wood": (
        ("wood_medium_oak", "medium", "7.5YR 5/6"),
        ("wood_light_maple", "light", "10YR 7/4"),
        ("wood_dark_walnut", "dark", "5YR 3/3"),
        ("wood_white_painted", "white", "N9"),
        ("wood_black_stained", "black", "N2"),
        ("wood_grey_weathered", "grey", "10YR 6/1"),
        ("wood_red_cherry", "red", "10R 4/6"),
        ("wood_orange_teak", "orange", "5YR 5/8"),
        ("wood_cream", "cream", "10YR 8/3"),
        ("wood_blue_painted", "blue", "5B 6/4"),
    ),
    "fabric": (
        ("fabric_grey", "grey", "N6"),
        ("fabric_white", "white", "N9"),
        ("fabric_cream", "cream", "10YR 8.5/2"),
        ("fabric_charcoal", "dark", "N3"),
        ("fabric_black", "black", "N1.5"),
        ("fabric_red", "red", "5R 4/10"),
        ("fabric_blue", "blue", "5PB 4/6"),
        ("fabric_green", "green", "5G 5/6"),
        ("fabric_yellow", "yellow", "5Y 8/8"),
        ("fabric_brown", "brown", "7.5YR 4/4"),
    ),
    "leather": (
        ("leather_brown", "brown", "5YR 3/4"),
        ("leather_black", "black", "N1.5"),
        ("leather_tan", "light", "10YR 6/6"),
        ("leather_cream", "cream", "10YR 8.5/2"),
        ("leather_red", "red", "7.5R 3/8"),
    ),
    "metal": (
        ("metal_steel", "grey", "N7"),
        ("metal_chrome", "light", "N8.5"),
        ("metal_black", "black", "N2"),
        ("metal_dark_iron", "dark", "N4"),
        ("metal_white", "white", "N9.5"),
        ("metal_brass", "gold", "2.5Y 7/8"),
        ("metal_copper", "copper", "10R 5/8"),
    ),
    "glass": (
        ("glass_clear", "light", "5BG 9/1"),
        ("glass_frosted", "white", "N8.5"),
        ("glass_smoked", "dark", "N3"),
        ("glass_blue", "blue", "5B 7/4"),
        ("glass_green", "green", "5G 7/4"),
    ),
    "plastic": (
        ("plastic_white", "white", "N9.5"),
        ("plastic_black", "black", "N1.5"),
        ("plastic_grey", "grey", "N6"),
        ("plastic_red", "red", "5R 4/12"),
        ("plastic_blue", "blue", "5PB 4/10"),
        ("plastic_green", "green", "5G 5/8"),
        ("plastic_yellow", "yellow", "5Y 8.5/10"),
        ("plastic_orange", "orange", "2.5YR 6/12"),
    ),
    "stone": (
        ("stone_grey_granite", "grey", "N5"),
        ("stone_white_marble", "white", "N9"),
        ("stone_cream_marble", "cream", "10YR 8/3"),
        ("stone_dark_granite", "dark", "N2.5"),
        ("stone_brown", "brown", "7.5YR 4/3"),
        ("stone_green", "green", "5G 4/3"),
        ("stone_red_brick", "red", "10R 4/6"),
    ),
    "ceramic": (
        ("ceramic_white", "white", "N9.5"),
        ("ceramic_cream", "cream", "10YR 8.5/2"),
        ("ceramic_grey", "grey", "N6"),
        ("ceramic_black", "black", "N2"),
        ("ceramic_blue", "blue", "5PB 6/6"),
        ("ceramic_green", "green", "5G 6/4"),
    ),
    "organic": (
        ("organic_leaf_green", "green", "5GY 5/6"),
        ("organic_dark_green", "dark", "5G 3/4"),
        ("organic_light_green", "light", "2.5GY 7/6"),
        ("organic_brown", "brown", "7.5YR 3/4"),
        ("organic_wicker", "yellow", "10YR 6/6"),
    ),
}

#: Colour/tone keywords (searched as lower-case substrings, in this order) -> tone family.
TONE_KEYWORDS: tuple[tuple[str, str], ...] = (
    ("black", "black"),
    ("white", "white"),
    ("eggshell", "cream"),
    ("cream", "cream"),
    ("beige", "cream"),
    ("ivory", "cream"),
    ("sand", "cream"),
    ("grey", "grey"),
    ("gray", "grey"),
    ("silver", "grey"),
    ("chrome", "light"),
    ("brass", "gold"),
    ("gold", "gold"),
    ("copper", "copper"),
    ("bronze", "copper"),
    ("maroon", "red"),
    ("cherry", "red"),
    ("red", "red"),
    ("pink", "red"),
    ("orange", "orange"),
    ("yellow", "yellow"),
    ("green", "green"),
    ("aqua", "blue"),
    ("teal", "blue"),
    ("turquoise", "blue"),
    ("robinegg", "blue"),
    ("blue", "blue"),
    ("purple", "blue"),
    ("brown", "brown"),
    ("walnut", "dark"),
    ("tan", "light"),
    ("dark", "dark"),
    ("light", "light"),
    ("pale", "light"),
    ("medium", "medium"),
    ("rich", "dark"),
    ("dull", "grey"),
)

#: When a class has no finish of the keyword's tone, try these tones in order.
TONE_FALLBACK: dict[str, tuple[str, ...]] = {
    "black": ("dark",),
    "white": ("light", "cream"),
    "cream": ("white", "light"),
    "grey": ("medium", "dark"),
    "gold": ("yellow", "orange", "light"),
    "copper": ("orange", "red", "brown"),
    "red": ("orange", "brown"),
    "orange": ("red", "yellow", "brown"),
    "yellow": ("gold", "cream", "light"),
    "green": ("dark",),
    "blue": ("grey",),
    "brown": ("dark", "medium"),
    "dark": ("black", "brown"),
    "light": ("white", "cream"),
    "medium": ("grey", "brown"),
}


#: Short keywords that must be a whole camel-case token ("Red" but not "Textured").
TOKEN_ONLY: frozenset[str] = frozenset({"red", "tan", "sand", "rich", "pale", "teal", "dull", "pink", "gold"})


def name_tokens(name: str) -> list[str]:
    """Camel-case / separator tokens of a material name, lower-case."""
    return [t.lower() for t in re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+", name)]


def tone_of(name: str) -> tuple[str, str] | None:
    """The first colour/tone keyword in a THOR material name as (keyword, tone), or None."""
    low = re.sub(r"[^a-z]", "", name.lower())
    tokens = set(name_tokens(name))
    for word, tone in TONE_KEYWORDS:
        if word in tokens if word in TOKEN_ONLY else word in low:
            return word, tone
    return None


def finish_for(name: str, cls: str) -> tuple[str, str]:
    """The finish of a THOR material ``name`` in material class ``cls`` and the rule used."""
    table = FINISH_LIBRARY[cls]
    by_tone = {tone: fname for fname, tone, _ in table}
    hit = tone_of(name)
    if hit is not None:
        word, tone = hit
        for t in (tone, *TONE_FALLBACK.get(tone, ())):
            if t in by_tone:
                return by_tone[t], f"keyword:{word}"
    return table[0][0], "default"


def munsell_to_colour(notation: str) -> dict[str, list[float]]:
    """Munsell notation -> sRGB (clipped), HSV and CIELAB (D65), as lists of floats."""
    import colour

    xyy = colour.munsell_colour_to_xyY(notation)
    xyz = colour.xyY_to_XYZ(xyy)
    ill_c = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["C"]
    ill_d65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    rgb = np.clip(colour.XYZ_to_sRGB(xyz, illuminant=ill_c), 0.0, 1.0)
    r, g, b = (float(v) for v in rgb)
    h, s, v = colorsys.rgb_to_hsv(r, g, b)
    xyz_d65 = colour.sRGB_to_XYZ(rgb)
    lab = colour.XYZ_to_Lab(xyz_d65, ill_d65)
    return {"rgb": [r, g, b], "hsv": [h, s, v], "lab": [float(x) for x in lab]}


__all__ = [
    "FINISH_LIBRARY",
    "TONE_FALLBACK",
    "TONE_KEYWORDS",
    "TOKEN_ONLY",
    "finish_for",
    "munsell_to_colour",
    "name_tokens",
    "tone_of",
]
