"""Benchmarking: jobs, a resumable SQLite results store, executors (process pool, Ray), gaps,
latency and reports (``mrta bench``, ``mrta report``, ``mrta demo``)."""
