"""pkmcheck's HTTP layer (FastAPI): routes, settings and error mapping only."""
