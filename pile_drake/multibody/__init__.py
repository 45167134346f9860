"""The multibody pile: the carrots as free bodies in a Drake ``MultibodyPlant``, pushed by
a PD-driven bar (or, in an arm scene, by the tool itself), a second physics engine beside
pymunk's (:mod:`pile_drake.pile`)."""
