"""The names of the files export writes (light: imported when the plugin loads)."""

#: File stem of one view written to disk (``lfgraph decode``): ``row`` / ``col`` are the 0-based
#: indices along ``u`` (top → bottom) and ``v`` (left → right), so ``view_00_00`` is the top-left
#: view and, for 15 × 15 views, ``view_07_07`` the centre one (offsets ``u = v = 0``).
VIEW_FILE_STEM = "view_{row:02d}_{col:02d}"


def view_file_stem(row: int, col: int) -> str:
    """The file stem of view ``(row, col)`` (0-based indices along ``u`` and ``v``)."""
    return VIEW_FILE_STEM.format(row=int(row), col=int(col))
