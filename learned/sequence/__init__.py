"""Old path of :mod:`learned.three_layer.sequence` (moved there in issue 22): its modules
(``pointer``, ``train``, ``held_karp``, ``evaluate``) are kept here as re-export shims for
importers of the old paths. Nothing is imported here."""
