#!/usr/bin/env bash
# Runs one bare-metal program under qemu-system-arm -M mps2-an385 (semihosting, -icount) after
# checking its map file for malloc; prints its text/data/bss. Exit 0 only if every line passed.
set -euo pipefail
elf=$1 map=$2 qemu=$3 size=$4

# A linked allocator shows in the map's memory map as code from newlib's malloc objects (or,
# compiled with function sections, as .text.malloc): look after "Linker script and memory map".
heap='^ \.text(\.(_?malloc|_malloc_r|free|_free_r))? .*(lib_a-(malloc|mallocr|free|freer)\.o\)|\.obj)$'
if sed -n '/^Linker script and memory map/,$p' "$map" | grep -E "$heap" | grep -Eq 'malloc|free'; then
  echo "FAIL heap: malloc or free is linked ($map)"
  exit 1
fi
# And in the symbol table (a long section name puts its address on the next line of the map).
nm=${size%size}nm
if "$nm" "$elf" | grep -Ewq '_?(malloc|free)(_r)?'; then
  echo "FAIL heap: malloc or free is in $elf"
  exit 1
fi
echo "PASS heap: no malloc or free in $map or in the symbol table"
"$size" "$elf"

out=$(timeout 240 "$qemu" -M mps2-an385 -cpu cortex-m3 -nographic -monitor none -serial none \
  -semihosting-config enable=on,target=native -icount shift=0 -kernel "$elf" 2>&1) || status=$?
echo "$out"
[ "${status:-0}" -eq 0 ] || { echo "FAIL: exit status ${status}"; exit 1; }
if grep -q '^FAIL' <<<"$out"; then exit 1; fi
grep -q '^PASS golden' <<<"$out" && grep -q '^PASS learner' <<<"$out"
