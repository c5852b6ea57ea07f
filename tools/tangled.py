"""The tangled-file format: one header line, then a `# %% FILE#NAME sha256:XXXXXXXXXX` marker per region.

The markers carry everything stitch needs (which region, and its fingerprint as last
tangled), so there is no side database.
"""

import re
from dataclasses import dataclass

from tools.errors import UserError
from tools.fingerprint import SHORT_HEX, fingerprint, normalize

HEADER_PREFIX = "# Generated from "
MARKER_PREFIX = "# %%"
MARKER = re.compile(r"^# %% (?P<id>[A-Za-z0-9_.\-]+#[A-Za-z0-9_\-]+) sha256:(?P<hex>[0-9a-f]{" + str(SHORT_HEX) + "})$")
_HEADER = re.compile(r"^# Generated from (?P<chapter>\S+) by `python -m tools tangle`")


def header(chapter_rel: str, file_rel: str) -> str:
    return (f"{HEADER_PREFIX}{chapter_rel} by `python -m tools tangle`; edit the chapter, "
            f"or edit here and run `python -m tools stitch {file_rel}`.")


def render(chapter_rel: str, file_rel: str, regions) -> str:
    """The full text of a tangled file; `regions` are chapter Regions in file order."""
    blocks = [f"# %% {r.id} sha256:{r.digest[:SHORT_HEX]}\n{r.text}" for r in regions]
    return header(chapter_rel, file_rel) + "\n" + "\n\n".join(blocks)


@dataclass
class TangledRegion:
    id: str
    marker_hex: str  # fingerprint of the region when it was tangled
    text: str  # normalized body as it is in the file now
    line: int  # 1-based line of the marker

    @property
    def edited(self) -> bool:
        """True when the body no longer matches the fingerprint in its marker."""
        return fingerprint(self.text)[:SHORT_HEX] != self.marker_hex


@dataclass
class TangledFile:
    chapter_rel: str
    regions: list[TangledRegion]


def parse(text: str, file_rel: str) -> TangledFile:
    """Read a tangled file back. Raises UserError on a damaged header or marker."""
    lines = text.replace("\r\n", "\n").split("\n")
    match = _HEADER.match(lines[0]) if lines else None
    if not match:
        raise UserError(file_rel, 1, "not a tangled file: the `# Generated from ...` header line is missing or damaged")
    regions: list[TangledRegion] = []
    body: list[str] = []
    for number, line in enumerate(lines[1:], start=2):
        if line.startswith(MARKER_PREFIX):
            marker = MARKER.match(line.rstrip())
            if not marker:
                raise UserError(file_rel, number, f"damaged region marker {line.strip()!r}: expected "
                                f"`# %% FILE#NAME sha256:{'x' * SHORT_HEX}`")
            if any(r.id == marker["id"] for r in regions):
                raise UserError(file_rel, number, f"damaged markers: region {marker['id']} appears twice")
            if regions:
                regions[-1].text = normalize("\n".join(body))
            elif any(b.strip() for b in body):
                raise UserError(file_rel, number - len(body), "code above the first region marker belongs to no "
                                "region; move it below a marker")
            regions.append(TangledRegion(marker["id"], marker["hex"], "", number))
            body = []
        else:
            body.append(line)
    if not regions:
        raise UserError(file_rel, 2, "damaged markers: no `# %% FILE#NAME sha256:...` region marker found")
    regions[-1].text = normalize("\n".join(body))
    return TangledFile(match["chapter"], regions)
