# Helpers shared by the bench_*.sh scripts (sourced, not run).
# total DIR: the total seconds of DIR/report.json
total() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]+'/report.json'))['seconds']['total_so_far'])" "$1"; }
# ratio LABEL DIR_A DIR_B: total(A) / total(B)
ratio() { python3 -c "import sys; print(f'  ratio {sys.argv[1]}: {float(sys.argv[2])/float(sys.argv[3]):.2f}')" "$1" "$(total "$2")" "$(total "$3")"; }
