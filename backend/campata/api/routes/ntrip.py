from fastapi import APIRouter

router = APIRouter(prefix="/api/ntrip", tags=["ntrip"])
