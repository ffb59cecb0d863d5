version: 1
name: café
root: Success
