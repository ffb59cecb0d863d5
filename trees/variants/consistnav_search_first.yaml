# VARIANT of trees/consistnav.yaml: the full tree with the failover routes reordered,
# return to search first (see failover_search_first.yaml).
#
# `extends` takes the full tree whole - its params, its subtrees and its root - and the
# `subtrees:` below replaces one of them, so the only difference in behaviour is the
# reordering: every leaf has the full tree's params (tests/test_tree_variants.py checks it),
# and --set changes this tree's params exactly as it changes the full tree's. Compare with:
#   consistnav-bt graph trees/variants/consistnav_search_first.yaml
version: 1
name: consistnav_search_first
description: ConsistNav variant - the failover routes with return-to-search first.
extends: ../consistnav.yaml
subtrees:
  failover: failover_search_first.yaml
