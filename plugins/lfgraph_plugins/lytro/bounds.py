"""Bounds on what the Lytro readers read from a container, checked before a byte of content is read."""

#: Largest image side in pixels (the Illum sensor is 7728 wide).
MAX_IMAGE_SIDE = 65536
#: Largest container file read into memory (an Illum .LFR is ≈ 55 MB, an F01 .lfp ≈ 16 MB).
MAX_CONTAINER_BYTES = 2 * 1024**3
