# The seed paper's tables, regenerated on the synthetic camera's three-object capture and on the
# real decoded Illum views (EPINET 2067, vignetted corners):
#   Table 3   — distortion: R (eq. 23) at the nine measurement points          (node: corrected_distortion)
#   Table 4/7 — BIQA Diff % of uncorrected and corrected vs original            (nodes: diff_uncorrected, diff_corrected)
#               and of the vignetting correction alone vs uncorrected         (node: diff_vignetting)
#   Table 8   — PSNR / SSIM of planar, hyperfan and shift-sum per object        (nodes: fr_planar, fr_hyperfan, fr_shiftsum)
#   Table 10  — store size and compute time of original vs corrected            (report: size/time table)
# Branches: original = all views; uncorrected = border views dropped, no dehazing;
# corrected = border dropped, dim views dehazed, distortion corrected. The EPINET set holds only
# the central 9×9 views of its decode (no outer ring to drop: its corners are the dim views), so
# its border crop is switched off with `per_capture`; its distortion coefficients are assumed
# (see the catalog: no calibration has run on that camera). FR-IQA reference = the
# shift-and-average refocus of the ORIGINAL light field at each object's α (paper §2.3.2).
catalog: ../data-catalog.yaml
captures: [synthetic-illum, epinet-illum-2067]
workdir: ../work/paper-tables
stages:
  decode:
    plugin: lenslet-decode        # the synthetic raw LFR is decoded; the EPINET views pass through
    inputs: {raw: source}
  original:
    plugin: select-views          # all views, as decoded (the identity selection)
    inputs: {lf: decode}
  uncorrected:
    plugin: select-views
    inputs: {lf: decode}
    params: {drop_border: 1}
    per_capture: {epinet-illum-2067: {drop_border: null}}
  corrected_vignetting:
    plugin: vignetting-correction
    inputs: {lf: decode}
    params: {drop_border: 1, threshold: 0.97, dehaze: true}   # the paper's step (off by default: docs/benchmarks/bench_dehaze.md)
    per_capture: {epinet-illum-2067: {drop_border: null, n_keep: null}}
  corrected:
    plugin: distortion-correction
    inputs: {lf: corrected_vignetting}
  search_original:
    plugin: alpha-search
    inputs: {lf: original}
  search_uncorrected:
    plugin: alpha-search
    inputs: {lf: uncorrected}
  search_corrected:
    plugin: alpha-search
    inputs: {lf: corrected}
  search_vignetting:
    plugin: alpha-search
    inputs: {lf: corrected_vignetting}
  biqa_vignetting:
    plugin: biqa
    inputs: {images: search_vignetting}
  diff_vignetting:
    plugin: biqa-diff
    inputs: {original: biqa_uncorrected, test: biqa_vignetting}
  biqa_original:
    plugin: biqa
    inputs: {images: search_original}
  biqa_uncorrected:
    plugin: biqa
    inputs: {images: search_uncorrected}
  biqa_corrected:
    plugin: biqa
    inputs: {images: search_corrected}
  diff_uncorrected:
    plugin: biqa-diff
    inputs: {original: biqa_original, test: biqa_uncorrected}
  diff_corrected:
    plugin: biqa-diff
    inputs: {original: biqa_original, test: biqa_corrected}
  reference:
    plugin: refocus-rois
    inputs: {lf: original, search: search_corrected}
  planar:
    plugin: planar-filter
    inputs: {lf: corrected, search: search_corrected}
    params: {from_search: true, bw: 0.04}
  hyperfan:
    plugin: hyperfan-filter
    inputs: {lf: corrected, search: search_corrected}
    params: {from_search: true, bw: 0.04, halfwidth: 0.25}
  fr_shiftsum:
    plugin: fr-iqa
    inputs: {reference: reference, test: search_corrected}
  fr_planar:
    plugin: fr-iqa
    inputs: {reference: reference, test: planar}
  fr_hyperfan:
    plugin: fr-iqa
    inputs: {reference: reference, test: hyperfan}
  report:
    plugin: html-report
    inputs:
      original: original
      uncorrected: uncorrected
      corrected_vignetting: corrected_vignetting
      corrected: corrected
      search_corrected: search_corrected
      diff_uncorrected: diff_uncorrected
      diff_corrected: diff_corrected
      diff_vignetting: diff_vignetting
      fr_shiftsum: fr_shiftsum
      fr_planar: fr_planar
      fr_hyperfan: fr_hyperfan
      planar: planar
      hyperfan: hyperfan
    params:
      title: "Seed paper tables (Khan et al. 2025) regenerated"
      paper:   # which input is the analogue of which of the paper's tables (shown beside its figures)
        corrected: [table3, table10:corrected]
        diff_vignetting: table7:corrected-uncorrected
        diff_corrected: table7:original-corrected
        diff_uncorrected: table7:original-uncorrected
        fr_planar: table8:planar
        fr_hyperfan: table8:hyperfan
        fr_shiftsum: table8:proposed
        original: table10:original
