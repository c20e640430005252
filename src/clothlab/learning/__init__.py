"""Learning: mixture-density behaviour cloning (needs the ``[learn]`` extra, PyTorch).

Importing this package does not import torch; the training modules do.
"""
