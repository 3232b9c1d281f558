"""The ``hybrid`` command's option values read from their text (``--param``, ``--x0``,
``--t-eval``, ``--policy``, ``--input`` and ``--hold``, ``--region``), each error naming its flag."""

from __future__ import annotations

import tomllib

import hybrid


def parse_param(text: str) -> tuple[str, float | list[float]]:
    if "=" not in text:
        raise hybrid.ModelError(f"--param '{text}': expected NAME=VALUE")
    name, value = text.split("=", 1)
    try:
        # TOML's value grammar reads numbers and [lists] without running anything.
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        raise hybrid.ModelError(f"--param '{text}': '{value}' is not a number or a list of numbers") from None
    return name.strip(), parsed


def parse_assignment(flag: str, text: str) -> tuple[str, float]:
    if "=" not in text:
        raise hybrid.ModelError(f"{flag} '{text}': expected NAME=VALUE")
    name, value = text.split("=", 1)
    try:
        return name.strip(), float(value)
    except ValueError:
        raise hybrid.ModelError(f"{flag} '{text}': '{value}' is not a number") from None


def parse_times(text: str) -> list[float]:
    """--t-eval: START:STOP:N (N evenly spaced times, both ends included) or T1,T2,..."""
    from hybrid.sweep import parse_values

    return parse_values(text, "--t-eval")


def parse_policy(text: str):
    if text in ("urgent", "lazy"):
        return text
    try:
        return int(text)
    except ValueError:
        raise hybrid.ModelError(f"--policy '{text}': expected urgent, lazy or an integer seed") from None


def parse_inputs(items: list[str], hold: str | None) -> dict:
    """--input NAME=VALUE (a constant) or NAME=T1:V1,T2:V2,... (samples, held as --hold)."""
    if hold is not None and not any(":" in item for item in items):
        # (found by a new user: `--hold linear` alone was accepted and did nothing)
        raise hybrid.ModelError(f"--hold {hold}: says how --input samples (NAME=T1:V1,T2:V2,...) are held, and "
                                "no --input gives samples")
    hold = hold or "zero"
    signals: dict = {}
    for item in items:
        if "=" not in item:
            raise hybrid.ModelError(f"--input '{item}': expected NAME=VALUE or NAME=T1:V1,T2:V2,...")
        name, text = (part.strip() for part in item.split("=", 1))
        if name in signals:
            raise hybrid.ModelError(f"--input: '{name}' is given twice")
        try:
            if ":" in text:
                samples = [tuple(float(v) for v in pair.split(":")) for pair in text.split(",")]
                if any(len(pair) != 2 for pair in samples):
                    raise ValueError
                signals[name] = hybrid.Signal([t for t, _ in samples], [v for _, v in samples], hold)
            else:
                signals[name] = float(text)
        except hybrid.ModelError as exc:  # a ValueError too: the Signal's own complaint, named
            raise hybrid.ModelError(f"--input '{item}': {exc}") from None
        except ValueError:
            raise hybrid.ModelError(f"--input '{item}': expected NAME=VALUE or NAME=T1:V1,T2:V2,... "
                                    "(numbers)") from None
    return signals


def parse_region(items: list[str]) -> dict[str, tuple[float, float]]:
    region = {}
    for item in items:
        try:
            name, span = item.split("=", 1)
            lo, hi = span.split(":", 1)
            region[name.strip()] = (float(lo), float(hi))
        except ValueError:
            raise hybrid.ModelError(f"--region '{item}': expected NAME=LOW:HIGH") from None
    return region
