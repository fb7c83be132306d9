"""Model profiles, versioned: an edit adds a version, nothing stored is ever changed.

A model is a name with its versions (``ModelProfile`` as JSON, without the boat-only
``[onboard]`` section) and its signing keys (the newest signs). A model is deleted only
while no run points at any of its versions.
"""

from __future__ import annotations

import json
import time

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from shared.config import ModelProfile
from shared.config.loader import parse_config
from shore.store.errors import ConflictError, NotFoundError
from shore.store.keys import fingerprint, new_key
from shore.store.tables import ModelRow, ModelVersionRow, RunRow, SigningKeyRow


def profile_json(profile: ModelProfile) -> str:
    """The stored form of a profile: its JSON without the ``[onboard]`` section."""
    return profile.model_copy(update={"onboard": None}).model_dump_json()


def load_profile(version: ModelVersionRow) -> ModelProfile:
    """The profile a version holds, validated again."""
    source = f"model {version.model.name} v{version.version}"
    return parse_config(json.loads(version.profile_json), ModelProfile, source)


def list_models(session: Session) -> list[ModelRow]:
    return list(session.scalars(select(ModelRow).order_by(ModelRow.name)))


def get_model(session: Session, model_id: int) -> ModelRow:
    row = session.get(ModelRow, model_id)
    if row is None:
        raise NotFoundError("model", model_id)
    return row


def find_model(session: Session, name: str) -> ModelRow | None:
    return session.scalars(select(ModelRow).where(ModelRow.name == name)).one_or_none()


def latest_version(model: ModelRow) -> ModelVersionRow:
    return model.versions[-1]


def get_version(model: ModelRow, version: int | None) -> ModelVersionRow:
    """``model``'s version numbered ``version``; its newest when ``version`` is None.

    Raises:
        NotFoundError: the model has no such version.
    """
    if version is None:
        return latest_version(model)
    for v in model.versions:
        if v.version == version:
            return v
    raise NotFoundError(f"version of model {model.name}", version)


def current_key(model: ModelRow) -> SigningKeyRow:
    return model.keys[-1]


def create_model(
    session: Session, profile: ModelProfile, key: bytes | None = None, comment: str = ""
) -> ModelRow:
    """A new model at version 1, with ``key`` (a new random one when None).

    Raises:
        ConflictError: a model of that name exists.
    """
    if find_model(session, profile.name) is not None:
        raise ConflictError(f"a model named {profile.name!r} exists (update it, or clone it)")
    now = time.time()
    model = ModelRow(name=profile.name, created_utc=now)
    session.add(model)
    model.versions.append(
        ModelVersionRow(
            version=1, profile_json=profile_json(profile), comment=comment, created_utc=now
        )
    )
    set_key(model, key if key is not None else new_key())
    session.flush()
    return model


def set_key(model: ModelRow, key: bytes) -> SigningKeyRow:
    """Make ``key`` the model's signing key from now on (the old ones stay, for old runs)."""
    row = SigningKeyRow(key=key, fingerprint=fingerprint(key), created_utc=time.time())
    model.keys.append(row)
    return row


def add_version(
    session: Session, model: ModelRow, profile: ModelProfile, comment: str = ""
) -> ModelVersionRow:
    """A new version of ``model`` holding ``profile``.

    Raises:
        ConflictError: the profile names another model (clone to make a new one).
    """
    if profile.name != model.name:
        raise ConflictError(
            f"the profile's name is {profile.name!r}, the model's is {model.name!r}: an update "
            "keeps the name (clone the model to make one of another name)"
        )
    row = ModelVersionRow(
        version=latest_version(model).version + 1,
        profile_json=profile_json(profile),
        comment=comment,
        created_utc=time.time(),
    )
    model.versions.append(row)
    session.flush()
    return row


def clone_model(session: Session, model: ModelRow, name: str) -> ModelRow:
    """A new model ``name`` starting from the newest version of ``model``, with a new key."""
    profile = load_profile(latest_version(model))
    renamed = parse_config(
        {**profile.model_dump(mode="json"), "name": name}, ModelProfile, f"clone {name}"
    )
    source = latest_version(model).version
    return create_model(session, renamed, comment=f"cloned from {model.name} v{source}")


def runs_using(session: Session, model: ModelRow) -> int:
    ids = [v.id for v in model.versions]
    n = session.scalar(select(func.count()).where(RunRow.model_version_id.in_(ids)))
    return int(n or 0)


def delete_model(session: Session, model: ModelRow) -> None:
    """Delete ``model`` with its versions and keys.

    Raises:
        ConflictError: a run points at one of its versions.
    """
    used = runs_using(session, model)
    if used:
        raise ConflictError(f"model {model.name!r} is used by {used} run(s) and is kept")
    session.delete(model)
    session.flush()
