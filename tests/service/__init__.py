"""API tests of the HTTP service, against real servers."""
