"""Lytro LFP / LFR containers, raw unpacking, white-image database and raw readers.

Public API (import from the modules named):

* :mod:`~lfgraph_plugins.lytro.container` — ``read_container(path)``, ``write_container(path, toc,
  payloads, *, toc_index=0)``, ``write_lfr(path, *, metadata, raw, private_metadata=None,
  extra_sections=())``, ``sha1_ref(payload)``, ``LytroFormatError``.
* :mod:`~lfgraph_plugins.lytro.raw` — ``unpack_10bit`` / ``pack_10bit``, ``unpack_12bit`` /
  ``pack_12bit``, ``unpack_raw`` / ``pack_raw``, ``raw_format(metadata)``, ``bayer_pattern``.
* :mod:`~lfgraph_plugins.lytro.illum_metadata` — ``illum_picture_metadata(...)``,
  ``illum_white_image_metadata(...)``, ``illum_private_metadata(...)``, told by the frozen models
  of :mod:`~lfgraph_plugins.lytro.illum_models` (``IllumRawFormat``, ``IllumMla``, ``IllumLens``,
  ``IllumShot``, ``IllumPictureSettings``).
* :mod:`~lfgraph_plugins.lytro.white_db` — ``select_white_image``, ``load_white_image``,
  ``write_white_image``.
* Readers ``lytro-lfr``, ``raw-image``, ``rawpy`` (:mod:`~lfgraph_plugins.lytro.readers`).
"""

from lfgraph import hookimpl


@hookimpl
def lfgraph_register_readers(register):
    from lfgraph_plugins.lytro.readers import LytroLfrReader, RawImageReader, RawpyReader

    register(LytroLfrReader)
    register(RawImageReader)
    register(RawpyReader)
