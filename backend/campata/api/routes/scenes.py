from fastapi import APIRouter

router = APIRouter(prefix="/api/scenes", tags=["scenes"])
