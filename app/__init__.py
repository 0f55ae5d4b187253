"""The Hilare web app: FastAPI server, RunManager, storage and the REST API over hilare_core."""
