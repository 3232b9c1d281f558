"""Reports: what was proved, what was only sampled, what was falsified."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any

OUTCOMES = ("proved", "undecided", "not falsified", "falsified", "skipped")


@dataclass
class Finding:
    """One condition checked.

    ``outcome``: ``"falsified"`` (``counterexample`` holds a state that violates it),
    ``"not falsified"`` (searched, nothing found: ``worst`` is the largest margin seen,
    negative meaning "held everywhere we looked"), ``"proved"`` (shown symbolically
    or structurally, for every state), or ``"skipped"`` (with the reason in ``detail``).
    """

    check: str
    subject: str
    outcome: str
    detail: str = ""
    worst: float | None = None
    worst_point: dict[str, float] | None = None
    counterexample: dict[str, float] | None = None
    method: str = ""
    effort: dict[str, int] = field(default_factory=dict)
    #: For an ``undecided`` proof: the share of the region's volume left, and the largest open boxes.
    volume_left: float | None = None
    undecided_boxes: list[dict[str, list[float]]] | None = None
    #: For a proof: the condition and its boxes (part of the report's certificate).
    certificate: dict | None = field(default=None, repr=False)

    def line(self) -> str:
        parts = [f"[{self.outcome}] {self.check}: {self.subject}"]
        if self.detail:
            parts.append(f"- {self.detail}")
        if self.counterexample:
            parts.append("counterexample " + ", ".join(f"{k}={v:.6g}" for k, v in self.counterexample.items()))
        if self.worst is not None and math.isfinite(self.worst):
            label = "largest upper bound certified" if self.outcome == "proved" else "largest margin seen"
            parts.append(f"({label} {self.worst:.3g})")
        if self.method:
            parts.append(f"[{self.method}" + (", " + ", ".join(f"{k} {v}" for k, v in self.effort.items())
                                              if self.effort else "") + "]")
        return " ".join(parts)


@dataclass
class Report:
    """A list of findings with a readable text form and JSON."""

    title: str
    findings: list[Finding] = field(default_factory=list)
    #: For proofs: the JSON-ready certificate (verification.check_certificate).
    certificate: dict | None = field(default=None, repr=False)

    @property
    def falsified(self) -> list[Finding]:
        return [f for f in self.findings if f.outcome == "falsified"]

    @property
    def ok(self) -> bool:
        """Nothing was falsified (which is not a proof unless every finding says proved)."""
        return not self.falsified

    @property
    def proved(self) -> bool:
        """Every finding was proved (for every point of its region)."""
        return bool(self.findings) and all(f.outcome == "proved" for f in self.findings)

    def to_dict(self) -> dict[str, Any]:
        findings = []
        for f in self.findings:
            item = asdict(f)
            item.pop("certificate")
            findings.append(item)
        return {"title": self.title, "ok": self.ok, "findings": findings}

    def save_certificate(self, path) -> None:
        """Write the certificate as JSON (floats as exact hexadecimal strings)."""
        from pathlib import Path

        if self.certificate is None:
            raise ValueError("this report has no certificate (it was not made by a prove_* function)")
        Path(path).write_text(json.dumps(self.certificate) + "\n")

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, default=float)

    def __str__(self) -> str:
        counts = {o: sum(f.outcome == o for f in self.findings) for o in OUTCOMES}
        head = f"{self.title}: " + ", ".join(f"{n} {o}" for o, n in counts.items() if n)
        return "\n".join([head] + ["  " + f.line() for f in self.findings])
