from fastapi import APIRouter

router = APIRouter(prefix="/api/models", tags=["models"])
