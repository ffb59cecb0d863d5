# The bad-input corpus (issue 8): each file holds exactly one error; the CLI must exit 1 and
# print exactly one line FILE:LINE[:COL]: error[CODE]: ... for it. {file} is the case's
# absolute path, {tmp} a fresh empty folder; `expect` is the code (or a substring) of that line.

# -- trees: the bounded YAML reader and the compiler (docs/trees.md, "Errors", "Bounded input")
- file: trees/alias_bomb.yaml
  argv: [validate, "{file}"]
  expect: yaml-too-large
- file: trees/decorator_with_a_list.yaml
  argv: [validate, "{file}"]
  expect: bad-structure
- file: trees/deep_nesting.yaml
  argv: [validate, "{file}"]
  expect: yaml-too-large
- file: trees/duplicate_key.yaml
  argv: [validate, "{file}"]
  expect: bad-structure
- file: trees/empty.yaml
  argv: [validate, "{file}"]
  expect: bad-structure
- file: trees/empty_composite.yaml
  argv: [validate, "{file}"]
  expect: bad-structure
- file: trees/missing_root.yaml
  argv: [validate, "{file}"]
  expect: missing-key
- file: trees/not_utf8.yaml
  argv: [validate, "{file}"]
  expect: yaml-syntax
- file: trees/param_type.yaml
  argv: [validate, "{file}"]
  expect: param-type
- file: trees/param_value.yaml
  argv: [validate, "{file}"]
  expect: param-value
- file: trees/subtree_missing_file.yaml
  argv: [validate, "{file}"]
  expect: subtree-not-found
- file: trees/subtree_not_declared.yaml
  argv: [validate, "{file}"]
  expect: subtree-not-found
- file: trees/subtree_text_file.yaml
  argv: [validate, "{file}"]
  expect: bad-structure
- file: trees/tab_indent.yaml
  argv: [validate, "{file}"]
  expect: yaml-syntax
- file: trees/unclosed_flow.yaml
  argv: [validate, "{file}"]
  expect: yaml-syntax
- file: trees/undefined_ref.yaml
  argv: [validate, "{file}"]
  expect: undefined-ref
- file: trees/unknown_node.yaml
  argv: [validate, "{file}"]
  expect: unknown-node
- file: trees/unknown_param.yaml
  argv: [validate, "{file}"]
  expect: unknown-param
- file: trees/unknown_state.yaml
  argv: [validate, "{file}"]
  expect: unknown-state
- file: trees/unknown_top_key.yaml
  argv: [validate, "{file}"]
  expect: unknown-key
- file: trees/version_2.yaml
  argv: [validate, "{file}"]
  expect: version

# -- suites: checked whole before the first episode (docs/trials.md, "Suites")
- file: suites/alias_bomb.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: yaml-too-large
- file: suites/duplicate_key.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/duplicate_seed.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/episodes_per_scene_0.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/missing_episodes_per_scene.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/negative_seed.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/params_n_rooms_0.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/params_size_range.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/params_unknown.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/perception_confusion_row_sum.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/perception_not_a_number.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/perception_out_of_range.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/perception_ranges_crossed.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/perception_unknown_knob.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/protocol_max_steps_fraction.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/protocol_min_start_distance_1000.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/protocol_min_start_distance_unmet.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/protocol_unknown_key.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/scene_file_missing.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/scene_file_with_an_error.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: unknown-category
- file: suites/unknown_generator.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/unknown_target.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/unknown_top_key.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/version_2.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/yaml_syntax.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite

# -- scene specs: every problem at its place, the 50 m size cap (docs/scenes.md, "Errors")
- file: specs/alias_bomb.yaml
  argv: [scenes, check, "{file}"]
  expect: yaml-too-large
- file: specs/bounds_100km.yaml
  argv: [scenes, check, "{file}"]
  expect: scene-too-large
- file: specs/color_out_of_range.yaml
  argv: [scenes, check, "{file}"]
  expect: bad-number
- file: specs/diagonal_wall.yaml
  argv: [scenes, check, "{file}"]
  expect: bad-wall
- file: specs/door_off_wall.yaml
  argv: [scenes, check, "{file}"]
  expect: door-off-wall
- file: specs/door_too_narrow.yaml
  argv: [scenes, check, "{file}"]
  expect: bad-number
- file: specs/duplicate_key.yaml
  argv: [scenes, check, "{file}"]
  expect: duplicate-key
- file: specs/duplicate_object_id.yaml
  argv: [scenes, check, "{file}"]
  expect: duplicate-id
- file: specs/duplicate_room_name.yaml
  argv: [scenes, check, "{file}"]
  expect: duplicate-room
- file: specs/empty.yaml
  argv: [scenes, check, "{file}"]
  expect: empty-spec
- file: specs/no_structure.yaml
  argv: [scenes, check, "{file}"]
  expect: no-structure
- file: specs/object_in_wall.yaml
  argv: [scenes, check, "{file}"]
  expect: object-in-wall
- file: specs/object_outside.yaml
  argv: [scenes, check, "{file}"]
  expect: object-outside
- file: specs/overlapping_rooms.yaml
  argv: [scenes, check, "{file}"]
  expect: overlapping-rooms
- file: specs/overlapping_walls.yaml
  argv: [scenes, check, "{file}"]
  expect: overlapping-walls
- file: specs/rect_100km.yaml
  argv: [scenes, check, "{file}"]
  expect: scene-too-large
- file: specs/room_without_rect.yaml
  argv: [scenes, check, "{file}"]
  expect: missing-key
- file: specs/rooms_100km_apart.yaml
  argv: [scenes, check, "{file}"]
  expect: scene-too-large
- file: specs/rooms_not_a_list.yaml
  argv: [scenes, check, "{file}"]
  expect: bad-type
- file: specs/size_not_finite.yaml
  argv: [scenes, check, "{file}"]
  expect: bad-number
- file: specs/start_in_furniture.yaml
  argv: [scenes, check, "{file}"]
  expect: bad-start
- file: specs/unknown_category.yaml
  argv: [scenes, check, "{file}"]
  expect: unknown-category
- file: specs/unknown_key.yaml
  argv: [scenes, check, "{file}"]
  expect: unknown-key
- file: specs/unknown_room.yaml
  argv: [scenes, check, "{file}"]
  expect: unknown-room
- file: specs/unknown_room_type.yaml
  argv: [scenes, check, "{file}"]
  expect: unknown-room-type
- file: specs/version_2.yaml
  argv: [scenes, check, "{file}"]
  expect: bad-version
- file: specs/wall_on_room_edge.yaml
  argv: [scenes, check, "{file}"]
  expect: overlapping-walls
- file: specs/yaml_syntax.yaml
  argv: [scenes, check, "{file}"]
  expect: yaml

# -- snapshots: damaged headers (docs/snapshots.md); a damage after the header is a warning, not an error
- file: snapshots/bad_source.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: snapshot-header
- file: snapshots/child_out_of_range.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: snapshot-header
- file: snapshots/cyclic_children.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: snapshot-header
- file: snapshots/empty.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: not-a-snapshot
- file: snapshots/gzip_not_json.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: not-a-snapshot
- file: snapshots/header_cut.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: snapshot-truncated
- file: snapshots/id_mismatch.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: snapshot-header
- file: snapshots/no_format.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: not-a-snapshot
- file: snapshots/no_header_line.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: not-a-snapshot
- file: snapshots/no_nodes.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: snapshot-header
- file: snapshots/nodes_not_a_list.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: snapshot-header
- file: snapshots/orphan_node.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: snapshot-header
- file: snapshots/plain_text.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: not-a-snapshot
- file: snapshots/shared_child.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: snapshot-header
- file: snapshots/sources_not_object.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: snapshot-header
- file: snapshots/version_99.snap.jsonl.gz
  argv: [replay, "{file}"]
  expect: snapshot-version

# Result folders (records/<case>/: run.json, episodes.jsonl, traces/), read by report and render.
- file: records/record_cause_disagrees_with_success
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-record
- file: records/record_error_is_a_string
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-record
- file: records/record_json_syntax_mid_file
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-results
- file: records/record_negative_steps
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-record
- file: records/record_not_an_object
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-record
- file: records/record_not_utf8
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-results
- file: records/record_only_an_id
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-record
- file: records/record_spl_above_one
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-record
- file: records/record_success_yes
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-record
- file: records/record_unknown_cause
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-record
- file: records/render_trace_bad_object
  argv: [render, "{file}", apartment-0001-e00, -o, "{tmp}/x.png"]
  expect: bad-trace
- file: records/render_trace_bad_step
  argv: [render, "{file}", apartment-0001-e00, -o, "{tmp}/x.png"]
  expect: bad-trace
- file: records/render_trace_not_gzip
  argv: [render, "{file}", apartment-0001-e00, -o, "{tmp}/x.png"]
  expect: bad-trace
- file: records/render_trace_not_json
  argv: [render, "{file}", apartment-0001-e00, -o, "{tmp}/x.png"]
  expect: bad-trace
- file: records/render_trace_truncated
  argv: [render, "{file}", apartment-0001-e00, -o, "{tmp}/x.png"]
  expect: bad-trace
- file: records/render_trace_without_steps
  argv: [render, "{file}", apartment-0001-e00, -o, "{tmp}/x.png"]
  expect: bad-trace
- file: records/run_json_a_list
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-run
- file: records/run_json_empty
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-run
- file: records/run_json_not_json
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-run
- file: records/run_json_tree_not_a_string
  argv: [report, "{file}", -o, "{tmp}/r"]
  expect: bad-run
- file: snapshots/view_version_3.snap.jsonl.gz
  argv: [view, "{file}", -o, "{tmp}/page.html"]
  expect: snapshot-version
- file: snapshots/view_version_string.snap.jsonl.gz
  argv: [view, "{file}", -o, "{tmp}/page.html"]
  expect: snapshot-version
- file: snapshots/view_recording_not_object.snap.jsonl.gz
  argv: [view, "{file}", -o, "{tmp}/page.html"]
  expect: snapshot-header
- file: snapshots/view_params_not_object.snap.jsonl.gz
  argv: [view, "{file}", -o, "{tmp}/page.html"]
  expect: snapshot-header

# BT.CPP XML for `import` (consistnav_bt/interop): what BT.CPP refuses, refused at the line.
- file: interop/lowercase_inverter.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml", --placeholders]
  expect: unknown-node
- file: interop/misspelled_builtin_port.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: unknown-port
- file: interop/decorator_two_children.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: bad-structure
- file: interop/non_numeric_count.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: port-type
- file: interop/mismatched_tag.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: xml-syntax
- file: interop/missing_include.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: include
- file: interop/include_cycle.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: include
- file: interop/unknown_subtree.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: subtree-not-found
- file: interop/no_main_tree.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: main-tree
- file: interop/empty_control.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: bad-structure
- file: interop/unknown_leaf.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: unknown-node
- file: interop/parallel_thresholds.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml", --placeholders]
  expect: no-equivalent
- file: interop/not_root.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: btcpp-structure
- file: interop/leaf_with_child.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: bad-structure
- file: interop/nested_too_deep.xml
  argv: [import, "{file}", -o, "{tmp}/t.yaml"]
  expect: xml-too-large
- file: suites/perception_unknown_detector.yaml
  argv: [trial, --tree, trees/consistnav.yaml, --suite, "{file}", --out, "{tmp}/out", --no-progress]
  expect: bad-suite
- file: suites/perception_detector_typo_eval.yaml
  argv: [perception, eval, --suite, "{file}", --episodes, "1"]
  expect: bad-suite
- file: suites/perception_dataset_duplicate_seed.yaml
  argv: [perception, dataset, --suite, "{file}", --out, "{tmp}/data"]
  expect: bad-suite
