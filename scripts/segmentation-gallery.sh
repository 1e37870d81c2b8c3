#!/usr/bin/env bash
# Renders the salient parts of every mesh in ../shared/assets/organic at k = 5..9 into
# docs/segmentation/ (PNGs + index.md). Usage: ./scripts/segmentation-gallery.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-build}/morphtable
out=docs/segmentation
mkdir -p "$out"
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
{
  echo "# Salient parts of the organic meshes, k = 5..9"
  echo
  echo "Made by \`scripts/segmentation-gallery.sh\` with \`morphtable partition MODEL --k K --png FILE\`:"
  echo "one colour per part; neighbouring parts always differ in colour. Parts per k in the headings."
  echo
} > "$out/index.md"
for model in ../shared/assets/organic/*; do
  name=$(basename "${model%.*}")
  echo "gallery: $name" >&2
  "$bin" partition "$model" --all --json "$out/$name.json" >/dev/null
  parts=$(python3 -c "import json,sys; print(' '.join(str(r['parts']) for r in json.load(open(sys.argv[1]))['results']))" "$out/$name.json")
  rm -f "$out/$name.json"
  echo "## $name — parts for k=5..9: $parts" >> "$out/index.md"
  echo >> "$out/index.md"
  row=""
  for k in 5 6 7 8 9; do
    "$bin" partition "$model" --k "$k" --png "$out/${name}_k$k.png" --size 320x240 >/dev/null
    row="$row ![${name} k=$k](${name}_k$k.png)"
  done
  echo "$row" >> "$out/index.md"
  echo >> "$out/index.md"
done
echo "gallery: wrote $out/index.md" >&2
