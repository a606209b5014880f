"""OpenAPI description of the multipart upload forms (the routes stream the body themselves, so
FastAPI cannot derive it from their signatures)."""

from __future__ import annotations

from typing import Any


def upload_form(file_description: str, **fields: dict[str, Any]) -> dict[str, Any]:
    """``openapi_extra`` for a route taking a multipart form: a required binary ``file`` part and the
    optional ``fields`` (name -> JSON Schema)."""
    return {
        "requestBody": {
            "required": True,
            "content": {
                "multipart/form-data": {
                    "schema": {
                        "type": "object",
                        "required": ["file"],
                        "properties": {
                            "file": {"type": "string", "format": "binary", "description": file_description},
                            **fields,
                        },
                    }
                }
            },
        }
    }
