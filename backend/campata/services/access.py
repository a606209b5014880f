"""Which organisation's data a user may read or change: the one place the API asks.

Every scene belongs to one organisation (:attr:`campata.index.SceneRecord.organisation`); its
models, photos, jobs and sessions belong to it through the scene. A user reads what belongs to the
organisations they are a member of, and changes it as their role there allows (viewer < inspector
< manager); a platform admin reads and changes everything.

Something of an organisation the user is not a member of is answered as if it did not exist (the
same 404 as for an unknown id: ids of other organisations cannot be probed); something the user may
read but not change is 403 (:class:`OrganisationRoleError`).

A photo in the inbox (in no scene) goes with whoever uploaded it: its author and the members of the
author's organisations read it, its author and their inspectors move it into a scene; so do
platform admins.

:func:`readable_graphs` gives the named graphs of the knowledge graph a user may query: the graphs
of their organisations' scenes, of the models in those scenes and of those models' georeference
revisions (every graph for a platform admin).
"""

from __future__ import annotations

from typing import TYPE_CHECKING
from urllib.parse import unquote

from campata import vocab
from campata.auth.roles import Role
from campata.auth.schema import DEFAULT_ORGANISATION
from campata.auth.store import User, UserNotFoundError
from campata.index import ModelRecord, SceneRecord
from campata.services.errors import ModelNotFoundError, PlatformError, SceneNotFoundError
from campata.stores.graph.base import GraphStore

if TYPE_CHECKING:
    from campata.platform import Platform


class OrganisationRoleError(PlatformError):
    """The user may read this but their role in its organisation does not allow the change (403)."""


class OrganisationChoiceError(PlatformError):
    """A new scene's organisation cannot be told, or is not one where the user may create scenes (422)."""


def check_role(user: User, organisation: str, required: Role, not_found: Exception) -> Role:
    """The user's role in ``organisation``: ``not_found`` raised when they are not a member,
    :class:`OrganisationRoleError` when the role is below ``required``."""
    role = user.role_in(organisation)
    if role is None:
        raise not_found
    if not role.allows(required):
        raise OrganisationRoleError(
            f"this needs the {required.value} role in organisation {organisation!r}; "
            f"{user.name!r} is {role.value} there")
    return role


def readable_organisations(user: User) -> frozenset[str] | None:
    """The organisations whose data the user reads; None: all of them (a platform admin)."""
    return user.organisations_with(Role.VIEWER)


def scene_for(platform: Platform, user: User, scene_id: str, required: Role = Role.VIEWER) -> SceneRecord:
    """The scene, when the user holds ``required`` in its organisation (404 / 403 otherwise)."""
    scene = platform.index.get_scene(scene_id)
    if scene is None:
        raise SceneNotFoundError(scene_id)
    check_role(user, scene.organisation, required, SceneNotFoundError(scene_id))
    return scene


def scene_organisation(platform: Platform, scene_id: str) -> str | None:
    scene = platform.index.get_scene(scene_id)
    return None if scene is None else scene.organisation


def model_for(platform: Platform, user: User, model_id: str, required: Role = Role.VIEWER) -> ModelRecord:
    """The (visible) model, when the user holds ``required`` in its scene's organisation."""
    model = platform.index.get_model(model_id)
    if model is None:
        raise ModelNotFoundError(model_id)
    organisation = scene_organisation(platform, model.scene_id)
    if organisation is None:
        raise ModelNotFoundError(model_id)
    check_role(user, organisation, required, ModelNotFoundError(model_id))
    return model


def check_model(platform: Platform, user: User, model_id: str, required: Role = Role.VIEWER) -> None:
    """As :func:`model_for`, for a model that may be hidden (being deleted): 404 only when it is
    unknown or of another organisation."""
    model = platform.index.get_model(model_id, include_hidden=True)
    organisation = None if model is None else scene_organisation(platform, model.scene_id)
    if organisation is None:
        raise ModelNotFoundError(model_id)
    check_role(user, organisation, required, ModelNotFoundError(model_id))


def readable_scene_ids(platform: Platform, user: User) -> set[str] | None:
    """The ids of the scenes the user reads; None: every scene (a platform admin)."""
    organisations = readable_organisations(user)
    if organisations is None:
        return None
    return {sid for sid, org in platform.index.scene_organisations().items() if org in organisations}


def scene_ids_with(platform: Platform, user: User, required: Role) -> set[str] | None:
    """The ids of the scenes where the user holds ``required``; None: every scene."""
    organisations = user.organisations_with(required)
    if organisations is None:
        return None
    return {sid for sid, org in platform.index.scene_organisations().items() if org in organisations}


def _author_shares(platform: Platform, user: User, author: str | None, required: Role) -> bool:
    """Whether ``author`` is the user, or a member of an organisation where the user holds ``required``."""
    if author is None:
        return False
    if author == user.name:
        return True
    mine = user.organisations_with(required) or frozenset()
    try:
        theirs = {m.organisation for m in platform.auth.get_user(author).memberships}
    except UserNotFoundError:
        return False
    return bool(mine & theirs)


def may_read_upload(platform: Platform, user: User, scene_id: str | None, author: str | None) -> bool:
    """Whether the user reads an upload (a photo, a session log) of ``scene_id``. One in no scene
    (the photo inbox) is read by its author and the members of the author's organisations."""
    if user.platform_admin:
        return True
    if scene_id is None:
        return _author_shares(platform, user, author, Role.VIEWER)
    organisation = scene_organisation(platform, scene_id)
    return organisation is not None and user.role_in(organisation) is not None


def may_change_upload(platform: Platform, user: User, scene_id: str | None, author: str | None) -> bool:
    """Whether the user changes (moves, deletes) an upload: an inspector of its scene's
    organisation; in no scene, its author or an inspector of one of the author's organisations."""
    if user.platform_admin:
        return True
    if scene_id is None:
        return _author_shares(platform, user, author, Role.INSPECTOR)
    organisation = scene_organisation(platform, scene_id)
    role = None if organisation is None else user.role_in(organisation)
    return role is not None and role.allows(Role.INSPECTOR)


def organisation_for_new_scene(user: User, requested: str | None) -> str:
    """Where a new scene of ``user`` goes: ``requested`` when they are a manager there; without
    one, the only organisation where they are a manager (the default organisation for a platform
    admin)."""
    if requested is not None:
        check_role(user, requested, Role.MANAGER,
                   OrganisationChoiceError(f"you are not a member of an organisation {requested!r}"))
        return requested
    if user.platform_admin:
        return DEFAULT_ORGANISATION
    managed = sorted(user.organisations_with(Role.MANAGER) or ())
    if len(managed) != 1:
        raise OrganisationChoiceError(
            "say which organisation the scene belongs to ('organisation': one of "
            f"{', '.join(managed) or 'none: you manage no organisation'})")
    return managed[0]


_ORGANISATION_PREFIX = vocab.organisation_iri("")


def readable_graphs(graph: GraphStore, user: User) -> set[str]:
    """The named graphs of ``graph`` the user may query: each scene graph of an organisation they
    are a member of, the graph of each model in those scenes and its georeference revisions
    (:func:`campata.vocab.model_georeference_iri`); every graph for a platform admin.
    Read from the scene graphs themselves (their ``campata:organisation``, absent on a scene made
    before organisations: the default one), so it holds for any process that shares the graph
    store."""
    if user.platform_admin:
        return set(graph.named_graphs())
    organisations = readable_organisations(user) or frozenset()
    rows = graph.select(
        vocab.sparql_prefixes() + "SELECT ?g ?organisation ?model WHERE { GRAPH ?g { ?scene a campata:Scene"
        " OPTIONAL { ?scene campata:organisation ?organisation } OPTIONAL { ?scene campata:hasModel ?model } } }")
    readable: set[str] = set()
    for row in rows:
        iri = str(row.get("organisation") or "")
        organisation = unquote(iri[len(_ORGANISATION_PREFIX):]) if iri.startswith(_ORGANISATION_PREFIX) \
            else DEFAULT_ORGANISATION
        if organisation in organisations:
            readable.add(str(row["g"]))
            if row.get("model"):
                readable.add(str(row["model"]))
                readable.add(str(row["model"]) + vocab.GEOREFERENCE_GRAPH_SUFFIX)
    return readable
