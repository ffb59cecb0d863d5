version: 1
name: nothing
rooms: []
