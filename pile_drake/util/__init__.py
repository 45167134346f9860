"""What every room leans on (no Drake): validated config dataclasses, atomic files,
interrupts, faults, memory estimates and the executor interface."""
