"""The one exception type of the design pipeline."""


class DesignError(ValueError):
    """Wrong input to the design pipeline (missing model, bad weights, bad range,
    uncontrollable or unstable point). `python -m lqr_design` prints it and exits 2."""
