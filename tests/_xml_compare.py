"""Compare two XML documents whose attributes hold floats, with a stated tolerance.

A generated file and its shipped copy agree on one machine bit for bit, but numpy's
results depend on the CPU's SIMD paths (AVX2 + FMA sums in another order), so on another
machine the last digits of generated floats differ (issue 22: ``...926883`` shipped,
``...926894`` generated). Tests therefore compare the parsed numbers, never the text.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

#: Tolerances of a regenerated model file against the shipped one: the numbers are float64
#: results written with repr (17 digits); another CPU changes them by a few ulp (1e-15
#: relative), and the home keyframe is a Newton closure converged to ~1e-14 (its last
#: digits follow the arithmetic). 1e-9 relative and 1e-12 absolute (m, rad) leave 4 orders
#: of margin and still catch any real change of a generator (a 1 um edit, say).
XML_RTOL = 1e-9
XML_ATOL = 1e-12


def _numbers(text: str) -> np.ndarray | None:
    try:
        return np.array([float(t) for t in text.split()], dtype=float)
    except ValueError:
        return None


def xml_differences(a: str, b: str, rtol: float = XML_RTOL, atol: float = XML_ATOL) -> list[str]:
    """Where two XML texts differ: tags, attribute names, non-numeric values exactly,
    numeric values (space-separated lists) within ``atol + rtol |b|``. Comments ignored."""
    out: list[str] = []

    def walk(x: ET.Element, y: ET.Element, where: str) -> None:
        here = f"{where}/{x.tag}[{x.get('name', '')}]"
        if x.tag != y.tag:
            out.append(f"{here}: tag {x.tag!r} != {y.tag!r}")
            return
        if set(x.attrib) != set(y.attrib):
            out.append(f"{here}: attributes {sorted(x.attrib)} != {sorted(y.attrib)}")
        for k in sorted(set(x.attrib) & set(y.attrib)):
            u, v = x.attrib[k], y.attrib[k]
            nu, nv = _numbers(u), _numbers(v)
            if nu is None or nv is None or nu.size == 0:
                if u != v:
                    out.append(f"{here}@{k}: {u!r} != {v!r}")
            elif nu.shape != nv.shape or not np.allclose(nu, nv, rtol=rtol, atol=atol):
                out.append(f"{here}@{k}: {u!r} != {v!r}")
        if (x.text or "").strip() != (y.text or "").strip():
            out.append(f"{here}: text differs")
        kx, ky = list(x), list(y)
        if len(kx) != len(ky):
            out.append(f"{here}: {len(kx)} children != {len(ky)}")
        for cx, cy in zip(kx, ky, strict=False):
            walk(cx, cy, here)

    walk(ET.fromstring(a), ET.fromstring(b), "")
    return out
