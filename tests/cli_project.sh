#!/usr/bin/env bash
# bounce project MAP --basis B --terms K: every basis projects a generated map and reports its error and time (text
# and JSON); a constant map is reproduced by every basis that holds constants exactly (SH order 1, PC, Haar's face
# scaling terms: relative L2 at rounding level); SG's NNLS reconstruction is never negative; --reconstruct writes
# an EXR and refuses to replace it without --force; bad flags and values get one error line and exit code 2.
# A 16-texel cube keeps it fast. python3 parses the JSON (a declared test dependency, as for cli_bench.sh).
source "$(dirname "$0")/cli.sh" "$@"
C="--cube-size 16"
json() { python3 -c "import json,sys; d=json.load(open('$T/out')); print($1)"; }

for spec in "sh --terms 9" "haar --terms 96" "zh --terms 3 --order 3" "sg --terms 12" "sg --terms 12 --fit ls" "pc --terms 24"; do
    expect "text: $spec" 0 "$B" project sky --basis $spec $C
    grep -q "relative L2 error" "$T/out"; check "text reports the error: $spec" "[ $? = 0 ]"
    expect "json: $spec" 0 "$B" project sky --basis $spec $C --json
    check "json names the basis: $spec" "[ \"\$(json 'd[\"basis\"]')\" = '${spec%% *}' ]"
    check "json error and time: $spec" "[ \"\$(json 'd[\"error\"][\"relative_l2\"] >= 0 and d[\"timing_ms\"][\"project\"] >= 0')\" = True ]"
done
expect "sg nnls" 0 "$B" project studio --basis sg --terms 24 $C --json
check "nnls is never negative" "[ \"\$(json 'd[\"error\"][\"min_value\"] >= 0 and d[\"error\"][\"negative_fraction\"] == 0')\" = True ]"
check "sg reports its Gram condition number" "[ \"\$(json 'd[\"gram_condition\"] >= 1')\" = True ]"
for spec in "sh --terms 1" "pc --terms 6" "pc --terms 96" "haar --terms 6"; do
    expect "constant: $spec" 0 "$B" project constant:1,2,3 --basis $spec $C --json
    check "constant reproduced: $spec" "[ \"\$(json 'd[\"error\"][\"relative_l2\"] < 1e-12')\" = True ]"
done
expect "haar json lists the kept terms with their index" 0 "$B" project sky --basis haar --terms 24 $C --json
check "24 kept" "[ \"\$(json 'len(d[\"coefficients\"]) == 24 and len(d[\"coefficients\"][0]) == 4')\" = True ]"
expect "reconstruct" 0 "$B" project sky --basis pc --terms 24 $C --reconstruct "$T/r.exr"
check "reconstruction written" "[ -s '$T/r.exr' ]"
expect "an existing --reconstruct needs --force" 2 "$B" project sky --basis pc --terms 24 $C --reconstruct "$T/r.exr"
expect "--force replaces it" 0 "$B" project sky --basis pc --terms 24 $C --reconstruct "$T/r.exr" --force
expect "tone-mapped png" 0 "$B" project sky --basis sg --terms 12 $C --reconstruct "$T/r.png" --exposure -2
check "png written" "[ \"\$(head -c 4 '$T/r.png' | tail -c 3)\" = PNG ]"

# One error line and exit 2 for each bad value.
for bad in "--basis sh --terms 10" "--basis sh --terms 121" "--basis pc --terms 7" "--basis pc --terms 54" \
           "--basis haar --terms 5" "--basis haar --terms 30000" "--basis haar --cube-size 12 --terms 24" \
           "--basis zh --terms 0" "--basis zh --terms 65" "--basis zh --terms 3 --order 11" "--basis sg --terms 513" \
           "--basis sg --terms 4 --fit lasso" "--basis sh --terms 9 --fit ls" "--basis sg --terms 4 --order 3" \
           "--basis wave --terms 4" "--basis sh" "--basis sh --terms 9 --cube-size 0" \
           "--basis sh --terms 9 --reconstruct $T/x.jpg" "--basis sh --terms 9 --exposure 99"; do
    expect_one_error "refused: $bad" "$B" project sky $bad
done
expect_one_error "missing map" "$B" project "$T/none.exr" --basis sh --terms 9
expect_one_error "no map" "$B" project --basis sh --terms 9
finish
