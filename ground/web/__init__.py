"""The operator page in the browser: a pad's live picture, top view, timeline and parameters (aiohttp)."""
