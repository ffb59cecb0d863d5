# The bad-input corpus: one entry per file (see README.md). {file}: the case's path,
# {tmp}: a fresh empty folder. expect: the error code its one line carries.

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
