#!/usr/bin/env bash
# Renders the salient parts of every mesh in ../shared/assets/organic (the default method at
# k = auto and 5..9, and the thesis method at k = 7 for comparison) into docs/segmentation/
# (PNGs + index.md). Usage: ./scripts/segmentation-gallery.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-build}/morphtable
out=docs/segmentation
mkdir -p "$out"
rm -f "$out"/*.png
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
# A private cache: the pictures show what the method computes, not hand edits kept in the user's cache.
export XDG_CACHE_HOME=$(mktemp -d)
trap 'rm -rf "$XDG_CACHE_HOME"' EXIT
{
  echo "# Salient parts of the organic meshes"
  echo
  echo "Made by \`scripts/segmentation-gallery.sh\` with \`morphtable partition MODEL --k K --png FILE\`:"
  echo "one colour per part; neighbouring parts always differ in colour. Each row: the default"
  echo "method at k = auto (the app's default) and k = 5..9 (the slider), then the thesis method"
  echo "(\`--method thesis\`, Antini et al. 2005) at its default k = 7. The method:"
  echo "[docs/segmentation.md](../segmentation.md)."
  echo
} > "$out/index.md"
for model in ../shared/assets/organic/*; do
  name=$(basename "${model%.*}")
  echo "gallery: $name" >&2
  "$bin" partition "$model" --all --json "$out/$name.json" >/dev/null
  "$bin" partition "$model" --k auto --json "$out/$name-auto.json" >/dev/null
  parts=$(python3 -c "import json,sys; print(' '.join(str(r['parts']) for r in json.load(open(sys.argv[1]))['results']))" "$out/$name.json")
  auto=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['results'][0]['parts'])" "$out/$name-auto.json")
  rm -f "$out/$name.json" "$out/$name-auto.json"
  echo "## $name — auto: $auto parts; k=5..9: $parts" >> "$out/index.md"
  echo >> "$out/index.md"
  "$bin" partition "$model" --k auto --png "$out/${name}_auto.png" --size 320x240 >/dev/null
  row="![${name} auto](${name}_auto.png)"
  for k in 5 6 7 8 9; do
    "$bin" partition "$model" --k "$k" --png "$out/${name}_k$k.png" --size 320x240 >/dev/null
    row="$row ![${name} k=$k](${name}_k$k.png)"
  done
  "$bin" partition "$model" --method thesis --k 7 --png "$out/${name}_thesis_k7.png" --size 320x240 >/dev/null
  row="$row ![${name} thesis k=7](${name}_thesis_k7.png)"
  echo "$row" >> "$out/index.md"
  echo >> "$out/index.md"
done
echo "gallery: wrote $out/index.md" >&2
