#!/usr/bin/env bash
# Puts the ground photographs the scenario suite uses into DEST (the build's photos folder):
# downloaded as Debian packages (not installed), the chosen files extracted, with each
# package's copyright file. Never committed: generated into the build. Idempotent.
#   boards/host_sim/photos/fetch-photos.sh DEST
set -euo pipefail
dest=${1:?usage: fetch-photos.sh DEST}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$dest/.debs"
cd "$dest/.debs"

fetch() {
  local pkg=$1
  ls "${pkg}"_*.deb >/dev/null 2>&1 && return 0
  apt-get download -q "$pkg" >/dev/null 2>&1 && return 0
  # A fresh machine may have no package lists yet.
  echo "fetch-photos: apt-get update (for $pkg)"
  apt-get update -qq >/dev/null
  apt-get download -q "$pkg" >/dev/null 2>&1 ||
    { echo "fetch-photos: cannot download $pkg"; exit 1; }
}

while read -r short pkg folder files; do
  case "$short" in ''|'#'*) continue ;; esac
  fetch "$pkg"
  tree="$dest/.debs/$pkg"
  if [ ! -d "$tree" ]; then
    rm -rf "$tree.tmp" && mkdir -p "$tree.tmp"
    dpkg-deb -x "${pkg}"_*.deb "$tree.tmp"
    mv "$tree.tmp" "$tree"
  fi
  mkdir -p "$dest/$short"
  for f in $files; do
    cp -u "$tree/$folder/$f" "$dest/$short/$f"
  done
  cp -u "$tree/usr/share/doc/$pkg/copyright" "$dest/$short/COPYRIGHT"
  dpkg-deb -f "${pkg}"_*.deb Version >"$dest/$short/VERSION"
done <"$here/photos.txt"
touch "$dest/.stamp"
