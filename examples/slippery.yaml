# A pile outside the shipped model's training range (friction 0.6): pieces that slide
# further. Run it with and without --adapt to compare.
model: linear
pushes: 30
pile: {count: 100, friction: 0.2}
