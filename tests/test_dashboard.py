"""The dashboard at `/`: served offline by the real app, and used in a real headless Chromium."""

import json
import os
import re
import shutil
import socket
import sqlite3
import threading
import time
from pathlib import Path

import httpx
import pytest
import uvicorn

from api import create_app
from conftest import REPO, SOLVER_DIR, solver_binary
from services import Settings
from tiny_config import tiny_config

STATIC = REPO / "api" / "static"
CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
MAP_TEXT = "type octile\nheight 8\nwidth 8\nmap\n" + "\n".join(["........"] * 3 + ["..@@@@.."] + ["........"] * 4) + "\n"


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _wait(client: httpx.Client, url: str, seconds: float = 300) -> dict:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        view = client.get(url).json()
        if view["status"] in ("done", "failed", "cancelled"):
            return view
        time.sleep(0.5)
    raise AssertionError(f"{url} still {view['status']} after {seconds} s")


@pytest.fixture(scope="module")
def server(tmp_path_factory, ray_cluster):
    """The real app under uvicorn on a free port, with two finished experiments and a validation."""
    solver_binary("pibt")
    settings = Settings(data_dir=tmp_path_factory.mktemp("dashboard"), solver_dir=SOLVER_DIR, num_cpus=2)
    port = _free_port()
    uvicorn_server = uvicorn.Server(uvicorn.Config(create_app(settings), host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=uvicorn_server.run, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{port}"
    with httpx.Client(base_url=url, timeout=60) as client:
        deadline = time.monotonic() + 60
        while not uvicorn_server.started:
            assert time.monotonic() < deadline, "uvicorn did not start"
            time.sleep(0.1)
        ids = [client.post("/experiments", json=tiny_config(name=name)).json()["id"] for name in ("first", "second")]
        validation = client.post("/validations", json={"maps": [{"name": "bar", "map": MAP_TEXT}],
                                                       "algorithms": [{"name": "pibt"}], "instances": 2, "agents": 4})  # fmt: skip
        assert validation.status_code == 201, validation.text
        for experiment_id in ids:
            assert _wait(client, f"/experiments/{experiment_id}")["status"] == "done"
        assert _wait(client, f"/validations/{validation.json()['id']}")["status"] == "done"
        yield url, client, ids, validation.json()["id"], settings.data_dir / "qdmapper.db"
    uvicorn_server.should_exit = True
    thread.join(timeout=30)


def test_the_page_and_its_files_are_served_without_external_resources(server):
    url, client, _, _, _ = server
    page = client.get("/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    scripts = re.findall(r'(?:src|href)="(/static/[^"]+)"', page.text)
    assert {"/static/dashboard.js", "/static/draw.js", "/static/colour.js", "/static/dashboard.css"} <= set(scripts)
    for path in scripts:
        assert client.get(path).status_code == 200, path
    for file in STATIC.iterdir():
        assert not re.search(r"https?://", file.read_text()), f"{file.name} loads something from the network"
    assert client.get("/static/nope.js").status_code == 404


def test_validation_jobs_are_listed(server):
    _, client, _, validation_id, _ = server
    jobs = client.get("/dashboard/validations").json()
    job = next(job for job in jobs if job["id"] == validation_id)
    assert job["status"] == "done" and job["progress"] == 1.0
    assert job["maps"] == ["bar"] and job["algorithms"] == ["pibt"] and (job["instances"], job["agents"]) == (2, 4)


@pytest.fixture(scope="module")
def browser():
    """Headless Chromium driven by selenium (Debian's chromium and chromium-driver packages)."""
    missing = [str(path) for path in (CHROMIUM, CHROMEDRIVER) if not path.exists()]
    if missing or shutil.which("chromedriver") is None:
        pytest.skip(f"no browser here ({', '.join(missing) or 'chromedriver not on PATH'}): `make browser` installs "
                    "Debian's chromium and chromium-driver")  # fmt: skip
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is missing: pip install -e '.[test]'")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for argument in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1400,1000"):
        options.add_argument(argument)
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    driver.set_page_load_timeout(60)
    yield driver
    driver.quit()


@pytest.fixture(scope="module")
def screenshots(tmp_path_factory) -> Path:
    """Where the pages' screenshots go: $QDMAPPER_SCREENSHOTS, or a pytest temporary folder."""
    folder = Path(os.environ.get("QDMAPPER_SCREENSHOTS") or tmp_path_factory.mktemp("screenshots"))
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _click_cell(driver, canvas, cell_index: int) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    x, y = driver.execute_script("return arguments[0].qdm.centreOf(arguments[1])", canvas, cell_index)
    size = canvas.size
    # Selenium offsets are from the element's centre.
    ActionChains(driver).move_to_element_with_offset(canvas, x - size["width"] / 2, y - size["height"] / 2).click().perform()


def test_clicking_a_cell_shows_its_map(server, browser, screenshots):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as ready
    from selenium.webdriver.support.ui import WebDriverWait

    url, client, ids, _, _ = server
    wait = WebDriverWait(browser, 30)
    browser.get(f"{url}/")
    rows = wait.until(ready.presence_of_all_elements_located((By.CSS_SELECTOR, "#experiments tr[data-experiment]")))
    assert {int(row.get_attribute("data-experiment")) for row in rows} == set(ids)
    assert "done" in rows[0].text and "16 / 16" in rows[0].text
    browser.save_screenshot(str(screenshots / "dashboard-experiments.png"))

    experiment_id = ids[0]
    rows[-1].click()  # newest first: the last row is the first experiment
    canvas = wait.until(ready.presence_of_element_located((By.CSS_SELECTOR, f"canvas.heatmap[data-experiment='{experiment_id}']")))
    cells = client.get(f"/experiments/{experiment_id}/archive").json()
    target = max(cells, key=lambda cell: cell["objective"])
    _click_cell(browser, canvas, target["index"])
    selector = f"canvas#map-{experiment_id}-{target['index']}[data-drawn='yes']"
    drawn = wait.until(ready.presence_of_element_located((By.CSS_SELECTOR, selector)))
    assert int(drawn.get_attribute("data-agents")) == 10  # the paper's ten agents of the first instance
    assert drawn.size["width"] > 100
    title = browser.find_element(By.ID, "elite-title").text
    assert title.startswith(f"Cell {target['index']} ")
    elite = client.get(f"/experiments/{experiment_id}/archive/{target['index']}").json()
    panel = browser.find_element(By.ID, "elite")
    run_rows = panel.find_elements(By.XPATH, ".//h3[starts-with(., 'runs')]/following-sibling::div[1]//tbody/tr")
    assert len(run_rows) == len(elite["runs"]) == 2
    links = {a.text: a.get_attribute("href") for a in panel.find_elements(By.CSS_SELECTOR, ".downloads a")}
    assert links[".map"].endswith(elite["map_url"]) and links[".scen 1"].endswith(elite["scen_urls"][0])
    assert "repair record" in panel.text.lower()
    # RSR objectives (C - RSR, about 150000.x) keep the decimals that tell cells apart.
    shown = browser.execute_script("return [150000.8933, 150000.0933, 0.0001234, 2.5e13, 12.3456].map(v => formatNumber(v, 5));")
    assert shown == ["150000.89", "150000.09", "1.23e-4", "2.50e+13", "12.346"]
    # The map canvas really shows the elite: obstacles are dark pixels where the .map has '@'.
    dark = browser.execute_script(
        "const c = arguments[0]; const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
        "let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i] < 80 && d[i + 1] < 80 && d[i + 2] < 80) n++;"
        "return n / (c.width * c.height);", drawn)  # fmt: skip
    obstacles = sum(line.count("@") for line in elite["map"].splitlines()[4:]) / (16 * 16)
    assert dark == pytest.approx(obstacles, abs=0.05)
    setup = browser.find_element(By.CSS_SELECTOR, "#environments p.setup")
    worker = next(e for e in client.get(f"/experiments/{experiment_id}/environments").json() if e["role"] == "worker")
    assert "1 worker set-up" in setup.text and f"pibt {worker['record']['programs']['pibt'][:10]}" in setup.text
    assert "error" not in setup.get_attribute("class")
    stats = {stat.find_element(By.CLASS_NAME, "label").text.lower(): stat.find_element(By.CLASS_NAME, "value").text
             for stat in browser.find_elements(By.CSS_SELECTOR, ".stats .stat")}  # fmt: skip
    assert stats["in edge cells from beyond the ranges"] == f"0 of {len(cells)} elites; 0.0% of all maps"
    repairs = client.get(f"/experiments/{experiment_id}").json()["repairs"]
    assert stats["repairs proved fewest changes"] == (
        f"{repairs['elites']['proved']} of {len(cells)} elites; {100 * repairs['evaluated']['proved_share']:.1f}% of all "
        f"maps, at most {repairs['evaluated']['max_gap']} cells above the bound")  # fmt: skip
    browser.save_screenshot(str(screenshots / "dashboard-experiment.png"))


def test_maps_from_two_worker_set_ups_are_flagged_on_the_experiment_page(server, browser):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as ready
    from selenium.webdriver.support.ui import WebDriverWait

    url, client, ids, _, database = server
    experiment_id = ids[1]
    worker = next(e for e in client.get(f"/experiments/{experiment_id}/environments").json() if e["role"] == "worker")
    rebuilt = {**worker["record"], "programs": {"pibt": "0" * 64}}
    with sqlite3.connect(database) as db:  # one map as if a node with another pibt build had evaluated it
        db.execute("insert into environments (fingerprint, record_json) values ('rebuilt-pibt-001', ?)", (json.dumps(rebuilt),))
        db.execute("update evaluations set environment = 'rebuilt-pibt-001' where id = "
                   "(select min(id) from evaluations where experiment_id = ?)", (experiment_id,))  # fmt: skip
    browser.get(f"{url}/#/experiments/{experiment_id}")
    # The page before (another experiment's) has a note too: wait for this experiment's.
    WebDriverWait(browser, 30).until(ready.text_to_be_present_in_element((By.CSS_SELECTOR, "h1"), f"Experiment {experiment_id}:"))
    selector = (By.CSS_SELECTOR, "#environments p.setup")
    WebDriverWait(browser, 30).until(ready.text_to_be_present_in_element(selector, "worker set-up"))
    setup = browser.find_element(*selector)
    assert "2 worker set-ups" in setup.text and "not all made alike" in setup.text and "15 + 1 maps" in setup.text
    assert "error" in setup.get_attribute("class")


def test_validations_and_comparison_pages(server, browser, screenshots):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as ready
    from selenium.webdriver.support.ui import WebDriverWait

    url, _, ids, validation_id, _ = server
    wait = WebDriverWait(browser, 30)
    browser.get(f"{url}/#/validations/{validation_id}")
    wait.until(ready.text_to_be_present_in_element((By.TAG_NAME, "main"), f"Validation {validation_id}: report"))
    assert "bar" in browser.find_element(By.TAG_NAME, "main").text
    setup = wait.until(ready.presence_of_element_located((By.CSS_SELECTOR, "main p.setup")))
    assert "1 worker set-up" in setup.text and "pibt " in setup.text
    browser.save_screenshot(str(screenshots / "dashboard-validations.png"))
    browser.get(f"{url}/#/compare/{ids[0]}/{ids[1]}")
    canvases = wait.until(lambda driver: driver.find_elements(By.CSS_SELECTOR, "canvas.heatmap") if len(
        driver.find_elements(By.CSS_SELECTOR, "canvas.heatmap")) == 2 else False)  # fmt: skip
    assert {int(c.get_attribute("data-experiment")) for c in canvases} == set(ids)
    # Each side says what made it: a comparison across set-ups is visible as such.
    assert len(browser.find_elements(By.CSS_SELECTOR, "[data-compare] p.setup")) == 2
    browser.save_screenshot(str(screenshots / "dashboard-compare.png"))
