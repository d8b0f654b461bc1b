#!/usr/bin/env bash
# Build the two base images docker-compose.yml names (python:3.11-slim for the project image,
# eclipse-mosquitto:2 for the broker) from Debian packages, for machines that cannot reach
# Docker Hub: one debootstrap'ed bookworm root file system with python3, pip, venv and
# mosquitto, imported under both names. The root file system tarball is cached (its path is
# $SAR_ROOTFS_CACHE, default /var/cache/uav-rf-sar/bookworm-rootfs.tar), so a second run only
# imports. Needs root, debootstrap and a running Docker engine.
#
# The machine's own extra CA certificates (/usr/local/share/ca-certificates, Debian's place for
# them, e.g. a TLS-inspecting proxy's) are trusted inside the images too, by the system and by
# pip, so that `pip install` in the Dockerfile reaches PyPI from where this machine does. The
# cache is keyed by them.
#
#   docker/base-images.sh            build (or reuse) the tarball, import both images
#   docker/base-images.sh --force    rebuild the tarball
set -euo pipefail

LOCAL_CAS=/usr/local/share/ca-certificates
ca_key=$(cat "$LOCAL_CAS"/*.crt 2>/dev/null | sha256sum | cut -c1-12)
CACHE=${SAR_ROOTFS_CACHE:-/var/cache/uav-rf-sar/bookworm-rootfs-$ca_key.tar}
MIRROR=${SAR_DEBIAN_MIRROR:-http://deb.debian.org/debian}
PACKAGES=python3,python3-pip,python3-venv,mosquitto,ca-certificates
IMAGES=("python:3.11-slim" "eclipse-mosquitto:2")

if [[ "${1:-}" == "--force" ]]; then rm -f "$CACHE"; fi

if [[ ! -s "$CACHE" ]]; then
    root=$(mktemp -d /tmp/sar-rootfs.XXXXXX)
    trap 'rm -rf "$root"' EXIT
    debootstrap --variant=minbase --include="$PACKAGES" bookworm "$root" "$MIRROR" >&2
    # What the stock eclipse-mosquitto image ships: a config for an open listener on 1883.
    printf 'listener 1883\nallow_anonymous true\n' > "$root/mosquitto-no-auth.conf"
    if compgen -G "$LOCAL_CAS/*.crt" >/dev/null; then
        cp "$LOCAL_CAS"/*.crt "$root/usr/local/share/ca-certificates/"
        chroot "$root" update-ca-certificates >/dev/null
        printf '[global]\ncert = /etc/ssl/certs/ca-certificates.crt\n' > "$root/etc/pip.conf"
    fi
    # The stock python image has `python`; keep the Dockerfile's commands working on both.
    ln -sf python3 "$root/usr/bin/python"
    # Smaller image: no apt lists, docs or caches.
    rm -rf "$root"/var/lib/apt/lists/* "$root"/var/cache/apt/*.bin "$root"/usr/share/doc/* \
           "$root"/usr/share/man/* "$root"/usr/share/locale/*
    mkdir -p "$(dirname "$CACHE")"
    tar -C "$root" -cf "$CACHE.part" .
    mv "$CACHE.part" "$CACHE"
fi

# Import only when the image is not already this tarball: a new import is a new image id, which
# would throw away every cached layer built on it.
stamp=$(stat -c '%s-%Y' "$CACHE")-$ca_key
for image in "${IMAGES[@]}"; do
    have=$(docker image inspect -f '{{index .Config.Labels "uav-rf-sar.rootfs"}}' "$image" \
           2>/dev/null || true)
    if [[ "$have" == "$stamp" ]]; then
        echo "$image is already $CACHE"
        continue
    fi
    docker import \
        --change "LABEL uav-rf-sar.rootfs=$stamp" \
        --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
        --change 'ENV LANG=C.UTF-8' \
        --change 'CMD ["/bin/bash"]' \
        "$CACHE" "$image" >/dev/null
    echo "imported $image from $CACHE"
done
