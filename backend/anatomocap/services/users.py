"""Users: admins manage everyone; lab managers the clinicians and lab managers of their own lab."""

from __future__ import annotations

from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from anatomocap.db.enums import Role
from anatomocap.db.models import ApiToken, BrowserSession, User
from anatomocap.services import audit
from anatomocap.services.auth import Passwords, validate_username
from anatomocap.services.common import Actor, Page, conflict_on_integrity, narrowed, one_or_not_found, paginate, scoped
from anatomocap.services.errors import InvalidInput, PermissionDenied
from anatomocap.services.labs import lab_for_new_record


def create_user(db: Session, passwords: Passwords, actor: Actor | None, *, username: str, password: str,
                role: Role, lab_id: int | None) -> User:
    """A new active user (``actor`` None: the command line, which may create anyone).

    Raises:
        PermissionDenied: a clinician, or a lab manager creating an admin.
        NotFound: a lab that does not exist or is not the lab manager's.
        InvalidInput: a malformed username, a weak password, or no lab for a lab manager or clinician.
        Conflict: the username is taken.
    """
    if actor is not None:
        actor.require(Role.admin, Role.lab_manager)
        if role is Role.admin and not actor.is_admin:
            raise PermissionDenied("only admins create admins", role=actor.role.value)
        if lab_id is not None or role is not Role.admin:
            lab_id = lab_for_new_record(db, actor, lab_id)
    if role is not Role.admin and lab_id is None:
        raise InvalidInput(f"a {role.value} belongs to a lab: name one", problem_type="lab-required")
    username = validate_username(username)
    password_hash = passwords.hash(password, [username])
    with conflict_on_integrity(db, f"the username {username!r} is taken", problem_type="username-taken",
                               username=username):
        user = User(username=username, role=role, lab_id=lab_id, password_hash=password_hash)
        db.add(user)
        db.flush()
        audit.record(db, actor, "create", "user", user.id, lab_id, username=username, role=role.value)
        db.commit()
    return user


def list_users(db: Session, actor: Actor, *, lab_id: int | None, role: Role | None, active: bool | None,
               username: str | None, limit: int, offset: int) -> Page[User]:
    actor.require(Role.admin, Role.lab_manager)
    statement = narrowed(scoped(select(User), actor, User.lab_id),
                         {User.lab_id: lab_id, User.role: role, User.is_active: active},
                         containing={User.username: username})
    return paginate(db, statement.order_by(User.id), limit, offset)


def get_user(db: Session, actor: Actor, user_id: int) -> User:
    """A user the actor manages (admins: anyone; lab managers: their lab's)."""
    actor.require(Role.admin, Role.lab_manager)
    return one_or_not_found(db, scoped(select(User).where(User.id == user_id), actor, User.lab_id), "user", user_id)


def set_active(db: Session, actor: Actor, user_id: int, active: bool) -> User:
    """(De)activate a user. Deactivation ends every token and browser session of the user at once.

    Raises:
        PermissionDenied: the actor's own account (type ``own-account``, so nobody locks the last admin
            out), or a lab manager acting on an admin.
    """
    user = get_user(db, actor, user_id)
    if user.id == actor.user_id:
        raise PermissionDenied("you cannot deactivate or reactivate your own account",
                               problem_type="own-account", user_id=user_id)
    if user.role is Role.admin and not actor.is_admin:
        raise PermissionDenied("only admins manage admins", role=actor.role.value)
    if user.is_active != active:
        user.is_active = active
        if not active:
            db.execute(delete(ApiToken).where(ApiToken.user_id == user.id))
            db.execute(delete(BrowserSession).where(BrowserSession.user_id == user.id))
        audit.record(db, actor, "activate" if active else "deactivate", "user", user.id, user.lab_id,
                     username=user.username)
        db.commit()
    return user
