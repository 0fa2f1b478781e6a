name: x: y
