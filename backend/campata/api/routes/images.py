from fastapi import APIRouter

router = APIRouter(prefix="/api/images", tags=["images"])
