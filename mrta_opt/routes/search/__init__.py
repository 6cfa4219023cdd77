"""The shared local search: :mod:`.driver` runs the neighbourhoods (one module each) on a
:class:`~.state.SearchState` until a pass changes nothing; see :mod:`.driver` for the list."""
