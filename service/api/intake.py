"""Receiving a request body: its Content-Type (415), size (413, declared or streamed) and time (408)."""

from __future__ import annotations

import anyio
from fastapi import Request

from service.api.errors import ApiError


def check_content_type(request: Request) -> None:
    content_type = request.headers.get("content-type")
    if not content_type:
        return
    media = content_type.split(";", 1)[0].strip().lower()
    if media == "application/json" or media.endswith("+json"):
        return
    raise ApiError(
        415, f"Content-Type must be application/json, got {media!r}", "unsupported_media_type", "Content-Type"
    )


async def read_body(request: Request, limit: int, timeout_s: float) -> bytes:
    """The raw body, refused early when too large (declared or streamed) or too slow (408)."""
    try:
        with anyio.fail_after(timeout_s):
            return await read_limited(request, limit)
    except TimeoutError:
        raise ApiError(
            408, f"the request body did not arrive within {timeout_s:g} s", "body_timeout"
        ) from None


async def read_limited(request: Request, limit: int) -> bytes:
    too_large = ApiError(413, f"request body exceeds the limit of {limit} bytes", "body_too_large")
    declared = request.headers.get("content-length")
    if declared is not None:
        try:
            declared_bytes = int(declared)
        except ValueError:
            raise ApiError(
                400, "invalid Content-Length header", "malformed_request", "Content-Length"
            ) from None
        if declared_bytes > limit:
            raise too_large
    chunks: list[bytes] = []
    total = 0
    async for chunk in request.stream():
        total += len(chunk)
        if total > limit:
            raise too_large
        chunks.append(chunk)
    return b"".join(chunks)
