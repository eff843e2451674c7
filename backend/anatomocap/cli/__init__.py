"""The ``anatomocap`` command, one module per command group; ``main`` assembles them."""
