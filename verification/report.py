"""Reports: what was proved, what was only sampled, what was falsified."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any

OUTCOMES = ("proved", "not falsified", "falsified", "skipped")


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

    def line(self) -> str:
        parts = [f"[{self.outcome}] {self.check}: {self.subject}"]
        if self.detail:
            parts.append(f"- {self.detail}")
        if self.worst is not None and math.isfinite(self.worst):
            parts.append(f"(worst margin {self.worst:.3g})")
        if self.counterexample:
            parts.append("counterexample " + ", ".join(f"{k}={v:.6g}" for k, v in self.counterexample.items()))
        if self.method:
            parts.append(f"[{self.method}" + (", " + ", ".join(f"{k} {v}" for k, v in self.effort.items())
                                              if self.effort else "") + "]")
        return " ".join(parts)


@dataclass
class Report:
    """A list of findings with a readable text form and JSON."""

    title: str
    findings: list[Finding] = field(default_factory=list)

    @property
    def falsified(self) -> list[Finding]:
        return [f for f in self.findings if f.outcome == "falsified"]

    @property
    def ok(self) -> bool:
        """Nothing was falsified (which is not a proof unless every finding says proved)."""
        return not self.falsified

    def to_dict(self) -> dict[str, Any]:
        return {"title": self.title, "ok": self.ok, "findings": [asdict(f) for f in self.findings]}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, default=float)

    def __str__(self) -> str:
        counts = {o: sum(f.outcome == o for f in self.findings) for o in OUTCOMES}
        head = f"{self.title}: " + ", ".join(f"{n} {o}" for o, n in counts.items() if n)
        return "\n".join([head] + ["  " + f.line() for f in self.findings])
