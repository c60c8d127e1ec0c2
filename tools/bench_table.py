"""Rebuild the table in BENCHMARKS.md from bench/results/*.json, and README's C size table.

Each results file holds {"area", "machine", "rows": [{"name", "rotorlab_us", "peer",
"peer_us", "ratio"}]}; ratios are rotorlab / peer, medians measured in the same run.
bench/results/codegen.json also holds "sizes" (bytes of .text, .rodata and the state
struct per generated law), written into README.md between the codegen-sizes markers.
"""

from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
START = "<!-- table:start -->"
END = "<!-- table:end -->"


def render() -> str:
    lines = [
        "| area | benchmark | rotorlab (µs, median) | peer | peer (µs, median) | ratio |",
        "|---|---|---:|---|---:|---:|",
    ]
    machines = set()
    for path in sorted((ROOT / "bench" / "results").glob("*.json")):
        data = json.loads(path.read_text())
        machines.add(str(data.get("machine", "")))
        for row in data["rows"]:
            lines.append(
                f"| {data['area']} | {row['name']} | {row['rotorlab_us']:.3g} | {row['peer']} "
                f"| {row['peer_us']:.3g} | {row['ratio']:.3g} |"
            )
    lines += ["", "Headline figures (the `metrics` of each results file, same runs):", ""]
    lines += ["| area | metric | value |", "|---|---|---:|"]
    for path in sorted((ROOT / "bench" / "results").glob("*.json")):
        data = json.loads(path.read_text())
        for key, value in data.get("metrics", {}).items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                lines.append(f"| {data['area']} | {key} | {value:.4g} |")
    lines.append("")
    lines.append("Machines: " + "; ".join(sorted(m for m in machines if m)))
    return "\n".join(lines)


def render_sizes() -> str | None:
    """The README table of generated-C sizes, or None without codegen results."""
    path = ROOT / "bench" / "results" / "codegen.json"
    if not path.exists():
        return None
    sizes = json.loads(path.read_text()).get("sizes", [])
    lines = [
        "| generated law | kind | scalar | .text (B) | .rodata (B) | state (B) | step (ns) |",
        "|---|---|---|---:|---:|---:|---:|",
    ]
    for r in sizes:
        lines.append(
            f"| {r['name']} | {r['law']} | {r['scalar']} | {r['text_bytes']} | "
            f"{r['rodata_bytes']} | {r['state_bytes']} | {r['step_ns']:.0f} |"
        )
    return "\n".join(lines)


def _replace_between(path: Path, start: str, end: str, body: str) -> None:
    text = path.read_text()
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    path.write_text(head + start + "\n" + body + "\n" + end + tail)


def main() -> None:
    _replace_between(ROOT / "BENCHMARKS.md", START, END, render())
    sizes = render_sizes()
    if sizes is not None:
        _replace_between(
            ROOT / "README.md", "<!-- codegen-sizes:start -->", "<!-- codegen-sizes:end -->", sizes
        )


if __name__ == "__main__":
    main()
