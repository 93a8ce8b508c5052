"""The XHGP model: GRU encoders, heterogeneous object- and type-level attention, traversal policy, decoder."""
