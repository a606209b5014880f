"""Roles of the platform, ordered: viewer < inspector < manager < admin.

A role grants everything the roles below it grant:

- ``viewer`` reads scenes, models, images and the knowledge graph (``/sparql``);
- ``inspector`` also uploads models and images and records findings;
- ``manager`` also creates and deletes scenes;
- ``admin`` also manages users and their API tokens.

>>> Role.MANAGER.allows(Role.INSPECTOR)
True
>>> Role.VIEWER.allows(Role.INSPECTOR)
False
>>> Role.parse("Admin")
<Role.ADMIN: 'admin'>
"""

from __future__ import annotations

from enum import Enum


class UnknownRoleError(ValueError):
    """A role name that is not one of viewer, inspector, manager, admin."""


class Role(str, Enum):
    VIEWER = "viewer"
    INSPECTOR = "inspector"
    MANAGER = "manager"
    ADMIN = "admin"

    @property
    def rank(self) -> int:
        """Position in the ladder, 0 for viewer up to 3 for admin."""
        return _RANKS[self]

    def allows(self, required: Role) -> bool:
        """True when this role is ``required`` or above it."""
        return self.rank >= required.rank

    @classmethod
    def parse(cls, name: str) -> Role:
        try:
            return cls(name.strip().lower())
        except ValueError:
            names = ", ".join(role.value for role in cls)
            raise UnknownRoleError(f"unknown role {name!r}: expected one of {names}") from None


_RANKS = {role: rank for rank, role in enumerate(Role)}
