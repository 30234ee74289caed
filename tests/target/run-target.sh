#!/usr/bin/env bash
# The emulated car computer: boots Debian's arm64 kernel under qemu-system-aarch64 (-M virt,
# cortex-a72, TCG with an instruction clock) with an initramfs made from Debian packages
# (busybox-static, can-utils), the kernel's own CAN, vcan, vivid, uinput, evdev, softdog and
# i2c-dev modules, and the cross-built solar binaries; runs tests/target/guest-init.sh there and
# reads its verdict from the serial console. Usage: run-target.sh BIN_DIR WORK_DIR
set -euo pipefail
bin=$(cd "$1" && pwd)
work=$2
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$work/debs"
work=$(cd "$work" && pwd)
sysroot=/usr/aarch64-linux-gnu

# Debian's arm64 packages (dpkg --add-architecture arm64 is tools/setup-deps.sh's); downloaded
# once, not installed.
kernel_pkg=$(apt-cache depends linux-image-arm64:arm64 | awk '/Depends: linux-image-[0-9]/ {print $2; exit}')
kernel_pkg=${kernel_pkg%:arm64}
cd "$work/debs"
for p in "$kernel_pkg" busybox-static can-utils; do
  ls "${p}"_*_arm64.deb >/dev/null 2>&1 || apt-get download -q "$p:arm64" >/dev/null 2>&1 ||
    { echo "run-target: cannot download $p:arm64 (is arm64 added? tools/setup-deps.sh)"; exit 1; }
done
rm -rf "$work/x" "$work/root"
mkdir -p "$work/x" "$work/root"/{bin,solar,lib,modules,proc,sys,dev,tmp,etc,var}
for d in "$work"/debs/*.deb; do dpkg-deb -x "$d" "$work/x"; done
kver=${kernel_pkg#linux-image-}
kernel=$work/x/boot/vmlinuz-$kver
mods=$work/x/lib/modules/$kver

# Modules in load order: each one's depends= (from its .modinfo) before it.
declare -A seen=()
order=()
modpath() { find "$mods" -name "$1.ko" -o -name "${1//_/-}.ko" | head -1; }
add() {
  local name=$1 path deps d
  [ -n "${seen[$name]:-}" ] && return
  seen[$name]=1
  path=$(modpath "$name")
  [ -n "$path" ] || { echo "run-target: module $name not in $kernel_pkg"; exit 1; }
  deps=$(aarch64-linux-gnu-objcopy -O binary --only-section=.modinfo "$path" /dev/stdout |
         tr '\0' '\n' | sed -n 's/^depends=//p' | tr ',' ' ')
  for d in $deps; do add "$d"; done
  cp "$path" "$work/root/modules/"
  order+=("$(basename "$path")")
}
for m in can can-raw can-dev vcan vivid uinput evdev softdog i2c-dev; do add "$m"; done
printf '%s\n' "${order[@]}" > "$work/root/modules/order"

cp "$work/x/bin/busybox" "$work/root/bin/busybox"
ln -s busybox "$work/root/bin/sh"
cp "$work/x/usr/bin/cansend" "$work/x/usr/bin/candump" "$work/root/bin/"
for l in ld-linux-aarch64.so.1 libc.so.6 libm.so.6 libstdc++.so.6 libgcc_s.so.1; do
  cp -L "$sysroot/lib/$l" "$work/root/lib/"
done
for b in solar-drive solar-drive-fixed solar-selftest solar-target-gamepad solar-target-can; do
  cp "$bin/$b" "$work/root/solar/"
done
cp "$here/guest-init.sh" "$work/root/init"
(cd "$work/root" && find . | cpio -o -H newc --quiet) | gzip -1 > "$work/initrd.gz"

echo "run-target: $kernel_pkg, modules: ${order[*]}"
start=$(date +%s)
set +e
# -icount shift=0: the guest's clock advances 1 ns per instruction executed (in real time
# while it is idle), so the machine it sees runs at a defined speed whatever the host's speed
# and load. icount runs TCG on one host thread: the two vCPUs together execute 1 instruction
# per ns, the guest kernel's work (vivid drawing frames) included. Assumed slower than a car
# computer (a 1.5 GHz Cortex-A72 at an IPC of 0.67 or more; not measured on one). Without it,
# TCG on a loaded host ran the drive loop 3-7 times slower than with it, and the 50 ms loop
# budget measured the host, not the program. Wall time still grows with the host's load.
timeout 280 qemu-system-aarch64 -M virt -cpu cortex-a72 -smp 2 -m 1024 -icount shift=0,sleep=on \
  -nographic -no-reboot -nic none \
  -kernel "$kernel" -initrd "$work/initrd.gz" \
  -append "console=ttyAMA0 rdinit=/init panic=-1 quiet loglevel=3" \
  > "$work/console.log" 2>&1
qemu_rc=$?
set -e
tr -d '\r' < "$work/console.log" | grep '^SOLAR-TARGET' | sed 's/^SOLAR-TARGET: //'
echo "run-target: qemu exited $qemu_rc after $(($(date +%s) - start)) s (console: $work/console.log)"
grep -q '^SOLAR-TARGET: RESULT PASS' <(tr -d '\r' < "$work/console.log")
