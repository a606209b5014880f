"""Prepare MinIO for the platform: the lake bucket, and a MinIO user allowed into that bucket only.

Run once per deployment (docker-compose.yml's ``minio-init``), and safely again: every step is
idempotent. The platform then signs its S3 requests as ``CAMPATA_S3_ACCESS_KEY``, never as the
MinIO root user.

Environment: MINIO_ENDPOINT (host:port), MINIO_SECURE (true/false, default false),
MINIO_ROOT_USER, MINIO_ROOT_PASSWORD, CAMPATA_S3_BUCKET, CAMPATA_S3_ACCESS_KEY,
CAMPATA_S3_SECRET_KEY.
"""

from __future__ import annotations

import json
import os
import sys
import time

from minio import Minio
from minio.credentials import StaticProvider
from minio.error import MinioAdminException, S3Error
from minio.minioadmin import MinioAdmin
from urllib3.exceptions import HTTPError

POLICY_NAME = "campata-lake"


def bucket_policy(bucket: str) -> dict:
    """An IAM policy (AWS IAM JSON policy grammar, as MinIO implements it) for one bucket."""
    return {
        "Version": "2012-10-17",
        "Statement": [
            {
                "Effect": "Allow",
                "Action": ["s3:GetBucketLocation", "s3:ListBucket", "s3:ListBucketMultipartUploads"],
                "Resource": [f"arn:aws:s3:::{bucket}"],
            },
            {
                "Effect": "Allow",
                "Action": [
                    "s3:GetObject",
                    "s3:PutObject",
                    "s3:DeleteObject",
                    "s3:AbortMultipartUpload",
                    "s3:ListMultipartUploadParts",
                ],
                "Resource": [f"arn:aws:s3:::{bucket}/*"],
            },
        ],
    }


def _env(name: str) -> str:
    value = os.environ.get(name, "")
    if not value:
        raise SystemExit(f"minio-init: {name} is not set")
    return value


def prepare(endpoint: str, secure: bool, root_user: str, root_password: str, bucket: str, app_key: str, app_secret: str) -> None:
    client = Minio(endpoint, access_key=root_user, secret_key=root_password, secure=secure)
    admin = MinioAdmin(endpoint=endpoint, credentials=StaticProvider(root_user, root_password), secure=secure)
    if client.bucket_exists(bucket):
        print(f"minio-init: bucket {bucket} exists")
    else:
        client.make_bucket(bucket)
        print(f"minio-init: created bucket {bucket}")
    admin.policy_add(POLICY_NAME, policy=bucket_policy(bucket))
    admin.user_add(app_key, app_secret)
    if _not_attached(admin, app_key):
        admin.attach_policy([POLICY_NAME], user=app_key)
    print(f"minio-init: user {app_key} may read and write bucket {bucket} only")


def _not_attached(admin: MinioAdmin, user: str) -> bool:
    info = json.loads(admin.user_info(user))
    return POLICY_NAME not in (info.get("policyName") or "").split(",")


def main() -> int:
    endpoint = _env("MINIO_ENDPOINT")
    secure = os.environ.get("MINIO_SECURE", "false").lower() == "true"
    args = (
        endpoint,
        secure,
        _env("MINIO_ROOT_USER"),
        _env("MINIO_ROOT_PASSWORD"),
        _env("CAMPATA_S3_BUCKET"),
        _env("CAMPATA_S3_ACCESS_KEY"),
        _env("CAMPATA_S3_SECRET_KEY"),
    )
    deadline = time.monotonic() + 60
    while True:
        try:
            prepare(*args)
            return 0
        except (HTTPError, OSError) as error:  # MinIO not answering yet
            if time.monotonic() > deadline:
                print(f"minio-init: MinIO at {endpoint} did not answer: {error}", file=sys.stderr)
                return 1
            time.sleep(1)
        except (S3Error, MinioAdminException) as error:
            print(f"minio-init: {error}", file=sys.stderr)
            return 1


if __name__ == "__main__":
    sys.exit(main())
