version: 1
name: bad
params: {k: 3}
root:
  retry: {num_failures: $kk, child: Success}
