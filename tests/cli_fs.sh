#!/usr/bin/env bash
# Outputs on file systems that refuse them, mounted for the test in a private mount namespace (unshare -m: root in a
# container, or a user namespace; skipped, exit 77, where neither works): a full disk leaves no part of an output
# set (the EXR and its PNG preview: both or neither), and a read-only folder is refused before any work, with its
# real reason (a cache folder there is not "missing").
source "$(dirname "$0")/cli.sh" "$@"
ns=(unshare -m --propagation private)
if ! "${ns[@]}" true 2>/dev/null; then
    ns=(unshare -rm --propagation private)
    "${ns[@]}" true 2>/dev/null || { echo "no private mount namespace (unshare -m): skipped"; exit 77; }
fi
# in_ns SCRIPT: runs a shell script inside a fresh mount namespace, with $B, $T and the test's environment.
in_ns() { B="$B" T="$T" "${ns[@]}" bash -c "$1"; }
in_ns 'mount -t tmpfs -o size=64k tmpfs "$T" 2>/dev/null' 2>/dev/null || { echo "cannot mount a tmpfs here: skipped"; exit 77; }
small=(--size 64x36 --shadow-size 64)

# ---- a full disk: the EXR fits, its PNG preview does not ---------------------------------------------------------------
expect "reference render (sizes)" 0 "$B" render cornell "${small[@]}" --out "$T/ref.exr"
exr=$(stat -c %s "$T/ref.exr") png=$(stat -c %s "$T/ref.png")
check "the PNG is smaller than a page (the test's premise)" "[ $png -le 4096 ]"
pages=$(( (exr + 4095) / 4096 ))
mkdir -p "$T/full"
# A tmpfs of exactly the EXR's pages: its temporary fits, the PNG's does not (ENOSPC).
in_ns "mount -t tmpfs -o size=$((pages * 4096)) tmpfs \"\$T/full\" && \"\$B\" render cornell ${small[*]} --out \"\$T/full/a.exr\"; echo \$? >\"\$T/rc\"; ls -A \"\$T/full\" >\"\$T/left\"" \
    >"$T/out" 2>"$T/err"
check "full disk: the render fails" "[ \"\$(cat '$T/rc')\" != 0 ]"
check "full disk: no EXR, no PNG, no temporary left" "[ ! -s '$T/left' ]"
grep -q 'No space left on device' "$T/err"; check "full disk: the error says so" "[ $? = 0 ]"
in_ns "mount -t tmpfs -o size=$(((pages + 2) * 4096)) tmpfs \"\$T/full\" && \"\$B\" render cornell ${small[*]} --out \"\$T/full/a.exr\" && [ -s \"\$T/full/a.exr\" ] && [ -s \"\$T/full/a.png\" ]" \
    >"$T/out" 2>"$T/err"
check "with room, the same command writes both (nothing in the way without --force)" "[ $? = 0 ]"

# ---- a read-only folder: refused before the work, with the reason --------------------------------------------------------
mkdir -p "$T/ro/cache"
ro_mount='mount --bind "$T/ro" "$T/ro" && mount -o remount,bind,ro "$T/ro"'
in_ns "$ro_mount && \"\$B\" bake cornell --rays 8 --out \"\$T/ro/x.prt\"" >"$T/out" 2>"$T/err"
rc=$?
check "bake into a read-only folder: exit 2" "[ $rc = 2 ]"
check "bake: one error line, before baking" "[ \$(wc -l <'$T/err') = 1 ] && grep -q 'Read-only file system' '$T/err'"
in_ns "$ro_mount && \"\$B\" render ${small[*]} --out \"\$T/ro/x.exr\"" >"$T/out" 2>"$T/err"
check "render into a read-only folder: exit 2, one line" "[ $? = 2 ] && [ \$(wc -l <'$T/err') = 1 ] && grep -q 'Read-only file system' '$T/err'"
in_ns "$ro_mount && BOUNCE_CACHE_DIR=\"\$T/ro/cache\" \"\$B\" bake cornell --rays 8" >"$T/out" 2>"$T/err"
check "a cache folder on a read-only file system: exit 2" "[ $? = 2 ]"
grep -q 'read-only file system' "$T/err"; check "the cache error says read-only, not just missing" "[ $? = 0 ]"
check "nothing written under the read-only folder" "[ -z \"\$(ls -A '$T/ro/cache')\" ]"
finish
