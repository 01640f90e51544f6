"""Checks an .rrd written by rerun_bridge with the rerun Python SDK (rerun-sdk==0.36.3).

Usage: python check_rrd.py FILE.rrd EXPECTED.json

EXPECTED maps a key (an entity path, or `PATH#anything` with an explicit "entity") to
{"component": "Archetype:field", "rows": N, optional "static", "timelines",
"instances" (items in each row's list), "width"/"height" (Image/DepthImage format),
"resolution" (Pinhole)}; the key "_blueprints" is the number of blueprint stores. Exits 1 naming every mismatch. Also runs
`rerun rrd verify FILE` (every column deserialises with the SDK's schemas) and prints
`rerun rrd stats FILE`.
"""

import json
import os
import subprocess
import sys

import rerun as rr  # noqa: F401  (the SDK whose reader is used)
from rerun.experimental import RrdReader


def main() -> int:
    rrd, expected_path = sys.argv[1], sys.argv[2]
    expected = json.load(open(expected_path))
    rerun_cli = os.path.join(os.path.dirname(sys.executable), "rerun")
    env = dict(os.environ, RERUN_ANALYTICS="0")
    subprocess.run([rerun_cli, "analytics", "disable"], env=env, capture_output=True)
    verify = subprocess.run([rerun_cli, "rrd", "verify", rrd], env=env, capture_output=True, text=True)
    stats = subprocess.run([rerun_cli, "rrd", "stats", rrd], env=env, capture_output=True, text=True)
    print("rerun rrd stats:\n" + stats.stdout[-3000:])
    errors = []
    if verify.returncode != 0:
        errors.append(f"rerun rrd verify failed ({verify.returncode}): {verify.stdout[-2000:]}{verify.stderr[-2000:]}")
    if stats.returncode != 0:
        errors.append(f"rerun rrd stats failed: {stats.stderr[-2000:]}")

    reader = RrdReader(rrd)
    recordings = reader.recordings()
    if len(recordings) != 1:
        errors.append(f"expected one recording, found {len(recordings)}")
    want_blueprints = expected.pop("_blueprints", None)
    if want_blueprints is not None and len(reader.blueprints()) != want_blueprints:
        errors.append(f"{len(reader.blueprints())} blueprints, expected {want_blueprints}")
    # entity -> component -> list of (static, timelines, value)
    found: dict[str, dict[str, list]] = {}
    for chunk in reader.stream().to_chunks():
        batch = chunk.to_record_batch()
        entity = chunk.entity_path.lstrip("/")
        timelines = sorted(n for n in chunk.timeline_names if n != "log_time" and n != "log_tick")
        for i, field in enumerate(batch.schema):
            meta = {k.decode(): v.decode() for k, v in (field.metadata or {}).items()}
            component = meta.get("rerun:component")
            if meta.get("rerun:kind") != "data" or component is None:
                continue
            for value in batch.column(i).to_pylist():
                if value is None:
                    continue
                found.setdefault(entity, {}).setdefault(component, []).append((chunk.is_static, timelines, value))

    for key, want in expected.items():
        entity = want.get("entity", key)
        comp = want["component"]
        rows = found.get(entity, {}).get(comp, [])
        if want.get("static"):
            # Static data: the latest write wins; count distinct rows once.
            rows = [r for r in rows if r[0]][-1:]
        if len(rows) != want["rows"]:
            errors.append(f"{entity} {comp}: {len(rows)} rows, expected {want['rows']} (components there: {sorted(found.get(entity, {}))})")
            continue
        for static, timelines, value in rows:
            if want.get("static", False) != static:
                errors.append(f"{entity} {comp}: static {static}, expected {want.get('static', False)}")
            if "timelines" in want and sorted(want["timelines"]) != timelines:
                errors.append(f"{entity} {comp}: timelines {timelines}, expected {sorted(want['timelines'])}")
            if "instances" in want and len(value) != want["instances"]:
                errors.append(f"{entity} {comp}: {len(value)} instances, expected {want['instances']}")
        if "width" in want:
            fmt_comp = comp.split(":")[0] + ":format"
            for _, _, fmt in found.get(entity, {}).get(fmt_comp, []):
                fmt = fmt[0]
                if (fmt["width"], fmt["height"]) != (want["width"], want["height"]):
                    errors.append(f"{entity}: image {fmt['width']}x{fmt['height']}, expected {want['width']}x{want['height']}")
        if "resolution" in want:
            res = [r for r in found.get(entity, {}).get("Pinhole:resolution", []) if r[0]]
            if not res or [round(x) for x in res[-1][2][0]] != want["resolution"]:
                errors.append(f"{entity}: pinhole resolution {res[-1][2] if res else None}, expected {want['resolution']}")

    summary = {e: {c: len(v) for c, v in comps.items()} for e, comps in sorted(found.items())}
    print("entities and rows per component:\n" + json.dumps(summary, indent=1))
    if errors:
        print("MISMATCHES:\n  " + "\n  ".join(errors))
        return 1
    print(f"OK: {len(expected)} expectations hold in {rrd}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
