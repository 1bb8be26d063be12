#!/usr/bin/env bash
# bounce render --method rsm --target-error E (issue 12; docs/model-selection.md "RSM: the sample count"): the pilot
# runs and chooses N and the filter, --verbose and --json say what it chose, its prediction and the pilot's cost, a
# tighter target never chooses a cheaper model, --samples wins (and says so), and the settings the predictor does
# not model (--temporal, --weights paper) are refused with one error line. Validation on (any message is exit 3).
# The predictor's accuracy is test_rsm_target's.
source "$(dirname "$0")/cli.sh" "$@"
small=(--size 64x36 --shadow-size 128 --rsm-size 32)
field() { python3 -c "import json,sys; m=json.load(open(sys.argv[1]))['model']; print(m.get(sys.argv[2], ''))" "$1" "$2"; }

expect "rsm --target-error 0.05" 0 "$B" render cornell --method rsm "${small[@]}" --target-error 0.05 --json --verbose --out "$T/a.exr"
cp "$T/out" "$T/a.json"
check "a.exr written" "[ -s '$T/a.exr' ]"
check "--verbose names the choice" "grep -q -- '--target-error 0.05: \\(N [0-9]*, filter \\(atrous\\|none\\), predicted error\\|every texel\\)' '$T/err'"
check "--verbose reports the pilot" "grep -q 'rsm: pilot: 31 frames (6 rotations at N 16 and 64, with and without the filter, and of the reference estimate' '$T/err'"
check "--json: chosen" "[ \"\$(field '$T/a.json' chosen)\" = True ]"
check "--json: the prediction meets the target" "[ \"\$(field '$T/a.json' predicted_meets_target)\" = True ]"
check "--json: a predicted error at most the target" \
    "python3 -c \"import sys; e=float(sys.argv[1]); sys.exit(not (0 <= e <= 0.05))\" \"\$(field '$T/a.json' predicted_error)\""
check "--json: the pilot's cost" "python3 -c \"import sys; sys.exit(not float(sys.argv[1]) > 0)\" \"\$(field '$T/a.json' pilot_ms)\""
n_a=$(field "$T/a.json" samples)

expect "rsm --target-error 0.01" 0 "$B" render cornell --method rsm "${small[@]}" --target-error 0.01 --json --out "$T/b.exr"
n_b=$(field "$T/out" samples)
echo "chosen N: $n_a at 5 %, $n_b at 1 % (0: every texel)"
# Every texel (0) costs more than any N (32^2 = 1024 texels here; the ladder below it).
check "a tighter target chooses at least as many samples" \
    "[ '$n_b' = 0 ] || { [ '$n_a' != 0 ] && [ '$n_b' -ge '$n_a' ]; }"

expect "--filter none restricts the choice" 0 "$B" render cornell --method rsm "${small[@]}" --target-error 0.05 --filter none --json --out "$T/c.exr"
check "--filter none: no filter chosen" "[ \"\$(field '$T/out' filter)\" = none ]"

expect "--samples wins" 0 "$B" render cornell --method rsm "${small[@]}" --target-error 0.05 --samples 16 --json --out "$T/d.exr"
check "--samples: said on stderr" "grep -q -- '--samples 16 given: it wins over --target-error' '$T/err'"
check "--samples: nothing chosen" "[ \"\$(field '$T/out' chosen)\" = False ]"

expect_one_error "--target-error with --temporal" "$B" render cornell --method rsm "${small[@]}" --target-error 0.05 --temporal 4 --out "$T/e.exr"
check "the error names --temporal" "grep -q -- 'not with --temporal' '$T/err'"
check "nothing written" "[ ! -e '$T/e.exr' ]"
expect_one_error "--target-error with --weights paper" "$B" render cornell --method rsm "${small[@]}" --target-error 0.05 --weights paper --out "$T/e.exr"
finish
