dims: 2
markers: [head, neck, hand]
bones: [[head, neck], [neck, hand]]
