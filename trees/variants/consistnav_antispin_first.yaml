# VARIANT of trees/consistnav.yaml: the full tree with AntiSpin as the first guard
# (see stability_guards_antispin_first.yaml).
#
# `extends` takes the full tree whole - its params, its subtrees and its root - and the
# `subtrees:` below replaces one of them, so the only difference in behaviour is the
# reordering: every leaf has the full tree's params (tests/test_tree_variants.py checks it),
# and --set changes this tree's params exactly as it changes the full tree's. Compare with:
#   consistnav-bt graph trees/variants/consistnav_antispin_first.yaml
#   consistnav-bt validate trees/variants/consistnav_antispin_first.yaml --set k_s=8
version: 1
name: consistnav_antispin_first
description: ConsistNav variant - the SAAC guards with AntiSpin first.
extends: ../consistnav.yaml
subtrees:
  guards: stability_guards_antispin_first.yaml
