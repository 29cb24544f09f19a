"""The error a reader reports: a category of formats/wvol.md "Decoder validation" and the
number of the check that failed, so a test can tell which rule refused a file."""

TRUNCATED = "truncated"
BAD_MAGIC = "bad-magic"
UNSUPPORTED_VERSION = "unsupported-version"
CORRUPT = "corrupt"
CHECKSUM_MISMATCH = "checksum-mismatch"
TOO_LARGE = "too-large"


class WvolError(Exception):
    def __init__(self, code, check, message):
        super().__init__(f"{code} (check {check}): {message}")
        self.code = code
        self.check = check
        self.message = message


def require(ok, check, code, message):
    """One line per validity check; the message is cheap, so it is built eagerly."""
    if not ok:
        raise WvolError(code, check, message)


def corrupt(check, message):
    return WvolError(CORRUPT, check, message)
