"""Environment records as text: what made a result, one line per worker set-up, for reports and the command line."""

from collections.abc import Sequence

from workers import record_differences, source_label


def environment_lines(entries: Sequence[dict], unit: str) -> list[str]:
    """One line per worker environment, then a warning when there is more than one.

    Parameters
    ----------
    entries : list of dict
        Environments as :meth:`Store.environments_of` or a validation report gives them
        (``fingerprint``, ``role``, ``nodes``, ``record`` and a count under ``unit``);
        the coordinator's are left out.
    unit : str
        The key of the count, as it is printed ("maps", "instances").
    """
    workers = [entry for entry in entries if entry["role"] == "worker"]
    lines = [f"set-up {entry['fingerprint']} ({entry[unit]} {unit} on {len(entry['nodes'])} node(s)): {_summary(entry['record'])}"
             for entry in workers]  # fmt: skip
    for other in workers[1:]:
        differences = "; ".join(record_differences(workers[0]["record"], other["record"]))
        lines.append(f"warning: set-up {other['fingerprint']} differs from {workers[0]['fingerprint']} in {differences}: "
                     "its runs are not comparable with the others'")  # fmt: skip
    return lines


def _summary(record: dict) -> str:
    made = f"QD-MAPPER {source_label(record)}"
    programs = [f"{name} {digest[:10]}" for name, digest in record.get("programs", {}).items()]
    packages = [f"{name} {version}" for name, version in record.get("packages", {}).items() if version]
    machine = f"Python {record.get('python')}, {record.get('cpu')}"
    return "; ".join([made, ", ".join(programs) or "no solver files", ", ".join(packages), machine])
