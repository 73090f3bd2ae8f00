#!/usr/bin/env bash
# Keeps BENCHMARKS.md current: runs the chosen benchmark scripts (scripts/bench-NAME.sh) and
# rewrites each one's section of BENCHMARKS.md, between the marker comments
#   <!-- bench:NAME begin -->  and  <!-- bench:NAME end -->,
# with the date, the command, the machine (nproc, CPU model, load average at the start) and the
# script's output (a Markdown table as it is, anything else in a code block). A section without
# markers is appended at the end. A failing or skipping script (its output starts with
# "skipping", e.g. the data is missing) leaves its section as it was and makes this script fail.
# Usage: scripts/bench-all.sh [NAME ...]        default: hard inspect (the short ones)
#   NAME: hard (cases/hard, ~10 min), inspect (Berea 400³, ~30 s), straining (Berea 200³,
#   ~30 min loaded), flow (native against OpenFOAM, hours for the 80³ cell: runs
#   scripts/bench-flow.sh $BENCH_FLOW_ARGS, default "40"; only when named).
#   Text before the markers (headings, notes on earlier runs) is kept as written.
set -euo pipefail
cd "$(dirname "$0")/.."
names=("${@:-hard inspect}")
# "${@:-a b}" gives one word "a b" when no arguments are given: split it
read -r -a names <<< "${names[*]}"
file=BENCHMARKS.md
cpu=$(awk -F': ' '/^model name/ {print $2; exit}' /proc/cpuinfo)
status=0
for name in "${names[@]}"; do
  script="scripts/bench-$name.sh"
  [ -x "$script" ] || { echo "bench-all: no executable $script" >&2; exit 2; }
  args=()
  if [ "$name" = flow ]; then read -r -a args <<< "${BENCH_FLOW_ARGS:-40}"; fi
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  when=$(date -u '+%Y-%m-%d %H:%M UTC')
  echo "bench-all: $script ${args[*]} (load $load)" >&2
  log=$(mktemp /tmp/poretrap-bench-all.XXXXXX)
  if ! "$script" "${args[@]}" > "$log"; then
    echo "bench-all: $script failed; its section of $file is left as it was" >&2
    cat "$log" >&2
    rm -f "$log"
    status=1
    continue
  fi
  if grep -q '^skipping' "$log"; then
    echo "bench-all: $script skipped ($(head -1 "$log")); its section of $file is left as it was" >&2
    rm -f "$log"
    status=1
    continue
  fi
  header="Measured $when by \`scripts/bench-all.sh $name\` (runs \`$script${args:+ ${args[*]}}\`) on $(nproc) cores ($cpu), load average at the start $load."
  python3 - "$file" "$name" "$header" "$log" <<'PY'
import os, sys
path, name, header, log = sys.argv[1:5]
out = open(log).read().strip("\n")
body = out if out.lstrip().startswith("|") else "```\n" + out + "\n```"
begin, end = f"<!-- bench:{name} begin -->", f"<!-- bench:{name} end -->"
section = f"{begin}\n{header}\n\n{body}\n{end}"
text = open(path).read() if os.path.exists(path) else "# Benchmarks\n"
if begin in text and end in text:
    a = text.index(begin)
    b = text.index(end) + len(end)
    text = text[:a] + section + text[b:]
else:
    text = text.rstrip("\n") + f"\n\n## {name}\n\n{section}\n"
tmp = path + ".tmp"
open(tmp, "w").write(text if text.endswith("\n") else text + "\n")
os.replace(tmp, path)
PY
  rm -f "$log"
  echo "bench-all: $file section '$name' rewritten" >&2
done
exit $status
