#!/usr/bin/env bash
# make_fuzz_corpus.sh BUILD_DIR CORPUS_DIR: seed corpora of the fuzz harnesses (tests/fuzz), one
# folder per harness: the repository's own maps, tracks, worlds, agents (text formats) and, from
# fuzz_seed_writer, a model file, an FQE checkpoint, a job-cache entry and an HDF5 dataset.
set -euo pipefail
build="$1"; out="$2"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
mkdir -p "$out"/{map_loader,csv_track,world_yaml,agent_yaml,dataset_h5,model_file,job_cache}
"$build/tests/fuzz/fuzz_seed_writer" "$out" >/dev/null
# map loader input: YAML \0 image \0 centerline CSV (the harness writes the image as map.pgm).
# A 12 x 12 cell crop of the bundled map keeps the executions fast.
python3 - "$root" "$out/map_loader" <<'PY'
import sys, pathlib
root, out = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
yaml = b"image: map.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
w = h = 12
px = bytearray()
for r in range(h):
    for c in range(w):
        px.append(0 if r in (0, h - 1) or c in (0, w - 1) else 254)
pgm = b"P5\n%d %d\n255\n" % (w, h) + bytes(px)
csv = b"# x_m, y_m, w_tr_right_m, w_tr_left_m\n1.5,1.5,0.5,0.5\n4.5,1.5,0.5,0.5\n4.5,4.5,0.5,0.5\n1.5,4.5,0.5,0.5\n"
(out / "square").write_bytes(yaml + b"\0" + pgm + b"\0" + csv)
real = root / "maps/lab_circuit/lab_circuit.yaml"
(out / "lab_yaml_only").write_bytes(real.read_bytes())
PY
for f in "$root"/maps/*/*.csv; do head -c 4096 "$f" > "$out/csv_track/$(basename "$f")"; done
cp "$root"/worlds/*.yaml "$out/world_yaml/"
cp "$root"/agents/*.yaml "$out/agent_yaml/"
printf 'ftg_1.0_2.0' > "$out/agent_yaml/name_ftg"
echo "corpus: $(find "$out" -type f | wc -l) seed files under $out"
