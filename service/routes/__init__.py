"""The routes of the API, one module per area; each only translates HTTP to a job."""
