# Sourced by the tests on the bundled MTG-I1 disk (real_disk_test.sh, landmarks_test.sh) with
# their arguments NEPHELE ROOT: sets nephele, root, python (/usr/bin/python3), tmp (removed on
# exit) and disk; skips the test (exit 77) without numpy or ffmpeg.
set -euo pipefail
nephele=$1 root=$2
python=/usr/bin/python3
$python -c "import numpy" 2>/dev/null || { echo "no numpy: skipped"; exit 77; }
command -v ffmpeg >/dev/null || { echo "no ffmpeg: skipped"; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
disk=$root/data/samples/mtg_i1_fci_ir_enhanced_fulldisk_20250623_1200Z.png
