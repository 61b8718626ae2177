dims: 3
markers:
  - a
  - b
bones: []
