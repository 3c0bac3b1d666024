"""HTTP layer: pydantic schemas, request conversion and the FastAPI app."""
