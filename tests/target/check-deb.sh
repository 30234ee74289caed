#!/usr/bin/env bash
# The car's .deb: builds it with CPack, lists its contents and control data, checks that every
# part a car builder expects is there for arm64, and verifies the systemd unit with
# systemd-analyze where it is installed. Usage: check-deb.sh BUILD_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
cd "$build"
rm -f solar_*_arm64.deb
cpack -G DEB >/dev/null
deb=$(ls solar_*_arm64.deb)
echo "check-deb: $deb ($(stat -c %s "$deb") bytes)"
dpkg-deb -c "$deb" | awk '{print $6}' | tee "$build/deb-contents.txt"
dpkg-deb -f "$deb" Package Version Architecture Depends
missing=0
for p in ./usr/bin/solar-drive ./usr/bin/solar-selftest ./usr/lib/systemd/system/solar-drive.service \
         ./usr/lib/udev/rules.d/70-solar-camera.rules ./etc/solar/car.toml ./var/lib/solar/ \
         ./usr/share/doc/solar/README.md; do
  grep -qx "$p" "$build/deb-contents.txt" || { echo "check-deb: missing $p"; missing=1; }
done
[ "$(dpkg-deb -f "$deb" Architecture)" = arm64 ] || { echo "check-deb: not arm64"; missing=1; }
dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles | grep -qx /etc/solar/car.toml ||
  { echo "check-deb: /etc/solar/car.toml is not a conffile"; missing=1; }
rm -rf "$build/deb-root"
dpkg-deb -x "$deb" "$build/deb-root"
readelf -h "$build/deb-root/usr/bin/solar-drive" | grep -q 'Machine: *AArch64' ||
  { echo "check-deb: solar-drive is not an aarch64 binary"; missing=1; }
if command -v systemd-analyze >/dev/null; then
  # Verified inside the unpacked package (so ExecStart's binary is the packaged one), with the
  # host's targets and slices beside it for the dependencies; any complaint (an unknown key is
  # only a warning to systemd) fails.
  unitdir=$build/deb-root/usr/lib/systemd/system
  for u in /lib/systemd/system/*.target /lib/systemd/system/*.slice; do
    [ -e "$unitdir/$(basename "$u")" ] || cp "$u" "$unitdir/"
  done
  out=$(systemd-analyze verify --root="$build/deb-root" /usr/lib/systemd/system/solar-drive.service 2>&1) ||
    missing=1
  [ -z "$out" ] || missing=1
  echo "check-deb: systemd-analyze verify: ${out:-no complaints}"
else
  echo "check-deb: systemd-analyze not installed: the unit was not verified"
fi
[ $missing = 0 ] && echo "check-deb: PASS"
exit $missing
