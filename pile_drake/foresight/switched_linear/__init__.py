"""The paper's switched-linear foresight model: one non-negative least-squares matrix per
push length acting in the push frame (``model``), the least-squares families (``lstsq``),
its fit on push-frame pairs (``fit``), and online adaptation of its rows (``adaptation``)."""
