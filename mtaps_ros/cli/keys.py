"""Make and list teachers' secret keys in a keystore directory.

  mtaps keys create DIR ID [ID ...]   a new random key per teacher id, DIR/<id>.key (DIR 0700, files 0600)
  mtaps keys list DIR                 each key's teacher id and fingerprint (never the key)

An existing key is never replaced. Give a person their file (`mtaps teach --id ID --key FILE`) over a
channel you trust; anyone holding it can teach under that id."""
import sys


def configure(parser):
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    create = actions.add_parser("create", help="create a key for each teacher id")
    create.add_argument("directory", help="keystore directory (created owner-only)")
    create.add_argument("teacher_ids", nargs="+", metavar="ID", help="teacher ids (a letter, then letters, "
                                                                    "digits, _)")
    listing = actions.add_parser("list", help="list the keys' teacher ids and fingerprints")
    listing.add_argument("directory", help="keystore directory")


def run(args):
    from mtaps_ros.core.auth import KeystoreError, create_key, key_path, load_keystore
    try:
        if args.action == "create":
            for teacher_id in args.teacher_ids:      # every id checked before any file is written
                if key_path(args.directory, teacher_id).exists():
                    raise KeystoreError(f"{key_path(args.directory, teacher_id)}: a key for {teacher_id!r} "
                                        "exists already (delete it to replace it)")
            for teacher_id in args.teacher_ids:
                key = create_key(args.directory, teacher_id)
                print(f"{key_path(args.directory, teacher_id)}  {key.fingerprint()}")
        else:
            keys = load_keystore(args.directory)
            for teacher_id, key in keys.items():
                print(f"{teacher_id}  {key.fingerprint()}")
            if not keys:
                print(f"{args.directory}: no keys", file=sys.stderr)
    except KeystoreError as error:
        print(f"mtaps keys: {error}", file=sys.stderr)
        return 2
    return 0
