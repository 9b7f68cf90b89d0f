"""Environment records as text: what made a result, one line per worker set-up, for reports and the command line."""

from collections.abc import Sequence

from workers import record_differences, source_label


def environment_lines(entries: Sequence[dict], unit: str) -> list[str]:
    """One line per worker environment, then a warning for each that differs from the first.

    Parameters
    ----------
    entries : list of dict
        Environments as :meth:`Store.environments_of` or a validation report gives them
        (``fingerprint``, ``role``, ``nodes``, ``record`` and a count under ``unit``);
        the coordinator's are left out.
    unit : str
        The key of the count, as it is printed ("maps", "instances").
    """
    described = with_lines(entries, unit)
    workers = [entry for entry in described if entry["role"] == "worker"]
    return [entry["line"] for entry in workers] + [entry["warning"] for entry in workers if entry["warning"]]


def with_lines(entries: Sequence[dict], unit: str) -> list[dict]:
    """The entries, each with its ``line`` and ``warning`` as :func:`environment_lines` prints them.

    A client prints them without this module's imports (``qdmapper submit``). The
    coordinator's line names it; its warning, and the first worker's, is None.
    """
    workers = [entry for entry in entries if entry["role"] == "worker"]
    described = []
    for entry in entries:
        if entry["role"] != "worker":
            line, warning = f"coordinator {entry['fingerprint']}: {_summary(entry['record'])}", None
        else:
            line = (f"set-up {entry['fingerprint']} ({entry[unit]} {unit} on {len(entry['nodes'])} node(s)): "
                    f"{_summary(entry['record'])}")  # fmt: skip
            warning = None if entry is workers[0] else _warning(workers[0], entry)
        described.append({**entry, "line": line, "warning": warning})
    return described


def _warning(first: dict, other: dict) -> str | None:
    differences = "; ".join(record_differences(first["record"], other["record"]))
    if not differences:
        return None
    return (f"warning: set-up {other['fingerprint']} differs from {first['fingerprint']} in {differences}: "
            "its runs are not comparable with the others'")


def _summary(record: dict) -> str:
    made = f"QD-MAPPER {source_label(record)}"
    programs = [f"{name} {digest[:10]}" for name, digest in record.get("programs", {}).items()]
    packages = [f"{name} {version}" for name, version in record.get("packages", {}).items() if version]
    machine = f"Python {record.get('python')}, {record.get('cpu')}"
    return "; ".join([made, ", ".join(programs) or "no solver files", ", ".join(packages), machine])
