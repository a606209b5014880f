"""Organisations and their members (platform admins only): a road authority, a contractor, an
inspection firm. Every scene belongs to one; a user belongs to one or more with a role in each
(viewer, inspector, manager) and reads and changes only what belongs to those
(:mod:`campata.services.access`). An installation made before organisations has its data in the
``default`` organisation, which cannot be removed.
"""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from fastapi import APIRouter, status
from pydantic import BaseModel, Field

from campata.api.deps import AdminUser, PlatformDep
from campata.api.routes.users import UserPublic, answers
from campata.auth import Organisation, Role
from campata.auth.dependencies import AuthStoreDep

router = APIRouter(prefix="/api/organisations", tags=["organisations"])


class OrganisationCreate(BaseModel):
    id: str = Field(min_length=1, max_length=64, pattern=r"^[a-z0-9](?:[a-z0-9-]*[a-z0-9])?$",
                    description="Short name that never changes, e.g. 'anas' or 'comune-napoli'.")
    title: str = Field(min_length=1, max_length=200, description="The name people read, e.g. 'ANAS S.p.A.'.")


class OrganisationUpdate(BaseModel):
    title: str = Field(min_length=1, max_length=200)


class MemberPublic(BaseModel):
    name: str
    role: Role


class OrganisationPublic(BaseModel):
    id: str
    title: str
    created_at: datetime
    scene_count: int
    members: list[MemberPublic] | None = Field(default=None, description="In the answer about one organisation.")

    @classmethod
    def of(cls, organisation: Organisation, scene_count: int,
           members: list[tuple[str, Role]] | None = None) -> OrganisationPublic:
        return cls(id=organisation.id, title=organisation.title, created_at=organisation.created_at,
                   scene_count=scene_count,
                   members=None if members is None else [MemberPublic(name=n, role=r) for n, r in members])


class OrganisationsPublic(BaseModel):
    data: list[OrganisationPublic]
    count: int


class MembershipUpdate(BaseModel):
    role: Literal[Role.VIEWER, Role.INSPECTOR, Role.MANAGER]


@router.get("")
def read_organisations(admin: AdminUser, auth: AuthStoreDep, platform: PlatformDep) -> OrganisationsPublic:
    found = [OrganisationPublic.of(o, platform.index.scene_count(o.id)) for o in auth.list_organisations()]
    return OrganisationsPublic(data=found, count=len(found))


@router.post("", status_code=status.HTTP_201_CREATED)
def create_organisation(body: OrganisationCreate, admin: AdminUser, auth: AuthStoreDep) -> OrganisationPublic:
    with answers():
        return OrganisationPublic.of(auth.create_organisation(body.id, body.title), 0, [])


@router.get("/{organisation}")
def read_organisation(organisation: str, admin: AdminUser, auth: AuthStoreDep,
                      platform: PlatformDep) -> OrganisationPublic:
    with answers():
        return OrganisationPublic.of(auth.get_organisation(organisation), platform.index.scene_count(organisation),
                                     auth.organisation_members(organisation))


@router.patch("/{organisation}")
def update_organisation(organisation: str, body: OrganisationUpdate, admin: AdminUser, auth: AuthStoreDep,
                        platform: PlatformDep) -> OrganisationPublic:
    with answers():
        return OrganisationPublic.of(auth.rename_organisation(organisation, body.title),
                                     platform.index.scene_count(organisation), auth.organisation_members(organisation))


@router.delete("/{organisation}", status_code=status.HTTP_204_NO_CONTENT,
               responses={409: {"description": "The default organisation, or one that still holds scenes."}})
def delete_organisation(organisation: str, admin: AdminUser, auth: AuthStoreDep, platform: PlatformDep) -> None:
    """Remove an organisation with its memberships (its members stay users). Refused while it holds
    scenes, and for the default organisation."""
    with answers():
        auth.delete_organisation(organisation, scene_count=platform.index.scene_count(organisation))


@router.put("/{organisation}/members/{name}")
def update_member(organisation: str, name: str, body: MembershipUpdate, admin: AdminUser,
                  auth: AuthStoreDep) -> UserPublic:
    """Make the user a member of the organisation with ``role`` (or change their role there)."""
    with answers():
        return UserPublic.of(auth.set_membership(name, organisation, body.role))


@router.delete("/{organisation}/members/{name}")
def delete_member(organisation: str, name: str, admin: AdminUser, auth: AuthStoreDep) -> UserPublic:
    """The user leaves the organisation: at once, they no longer read or change its scenes."""
    with answers():
        return UserPublic.of(auth.remove_membership(name, organisation))
