#!/usr/bin/env python3
"""Drives `armsweep gui` in headless Chromium (Debian's chromium and
chromium-driver) through Selenium, as a user would:

1. loads the page;
2. runs the default joint-angle case, then switches to tip mode, sets the
   radius and angle, and runs;
3. waits for the plots and the animation;
4. compares every figure shown, and the final tip coordinates, with
   `armsweep simulate --json` / `--trace` for the same settings;
5. sends malformed, unknown, oversized and too-long requests to the API
   (each must get a 4xx JSON error with the CLI's message), then checks that
   the page still runs a case and shows a bad value's error;
6. opens links: one setting only the form's inputs runs at once, one also
   naming a catalogue waits for Run, one naming a file outside the server's
   folder gets the same refusal whether the file exists or not;
7. frames the page from another origin (it must not display) and checks
   that the page raised no Content-Security-Policy violation.

Usage: check_gui.py BINARY [--screenshots DIR]
Prints "N passed, 0 failed" and exits 0 when every check holds.
"""

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import urllib.error
import urllib.parse
import urllib.request
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import Select, WebDriverWait

CHECKS = []


def check(condition, what):
    if not condition:
        raise AssertionError(what)
    CHECKS.append(what)


def cli(binary, settings, *extra):
    args = [binary, "simulate"]
    for k, v in settings.items():
        text = "[" + ", ".join(repr(float(x)) for x in v) + "]" if isinstance(v, list) else str(v)
        args += ["--set", f"{k}={text}"]
    return subprocess.run(args + list(extra), capture_output=True, text=True)


def post(url, body):
    request = urllib.request.Request(url + "api/simulate", data=body, method="POST",
                                     headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=60) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def shown(driver, element_id):
    raw = driver.find_element(By.ID, element_id).get_attribute("data-value")
    return None if raw == "null" else json.loads(raw) if raw.startswith("[") else raw


def wait_done(driver, timeout=60):
    WebDriverWait(driver, timeout).until(
        lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-state") in ("done", "error"))
    state = driver.find_element(By.TAG_NAME, "body").get_attribute("data-state")
    if state == "done":
        WebDriverWait(driver, timeout).until(
            lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-animation") == "done")
    return state


def click_run(driver):
    """Clears the page's state marks, then presses Run."""
    driver.execute_script("document.body.dataset.state = ''; document.body.dataset.animation = '';")
    driver.find_element(By.ID, "run").click()


def set_input(driver, element_id, value):
    el = driver.find_element(By.ID, element_id)
    el.clear()
    el.send_keys(str(value))


def compare_with_cli(binary, driver, label):
    """Every figure on the page equals `simulate --json`; the final tip, the trace's last row."""
    settings = driver.execute_script("return settings()")
    out = cli(binary, settings, "--json")
    check(out.returncode == 0, f"{label}: the CLI runs the page's settings {settings}: {out.stderr}")
    want = json.loads(out.stdout)
    tip = settings["trajectory.kind"] == "tip"
    for element_id, key in [("msqerr1", "msqerr1"), ("msqerr2", "msqerr2"),
                            ("max-position-error", "max_position_error"),
                            ("amplification", "prediction_amplification"),
                            ("final-error", "final_tip_error" if tip else "final_position_error"),
                            ("saturated", "saturated_periods"), ("status", "status")]:
        got = shown(driver, element_id)
        expected = want[key]
        if isinstance(expected, (int, float)) and got is not None:
            got = float(got)
        check(got == expected, f"{label}: {key} shown {got!r} equals the CLI's {expected!r}")
    with tempfile.TemporaryDirectory() as d:
        trace = os.path.join(d, "t.csv")
        out = cli(binary, settings, "--trace", trace)
        check(out.returncode == 0, f"{label}: the CLI writes the trace")
        with open(trace) as f:
            rows = f.read().splitlines()
        header, last = rows[0].split(","), [float(v) for v in rows[-1].split(",")]
        x, y = last[header.index("x_tip")], last[header.index("y_tip")]
    gx, gy = shown(driver, "final-tip")
    check(abs(gx - x) <= 1e-12 and abs(gy - y) <= 1e-12,
          f"{label}: final tip ({gx}, {gy}) equals the CLI trace's ({x}, {y})")
    live = (float(shown(driver, "live-x")), float(shown(driver, "live-y")))
    check(live == (gx, gy), f"{label}: the live X_T, Y_T end at the final tip")
    return want


class FramingPage:
    """Another origin (127.0.0.1 on another port) serving a page that frames `target`."""

    def __init__(self, target):
        page = (f'<!doctype html><title>framing</title><iframe id="victim" src="{target}" '
                'onload="this.dataset.loaded=\'yes\'" width="800" height="600"></iframe>').encode()

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self):
                self.send_response(200)
                self.send_header("Content-Type", "text/html; charset=utf-8")
                self.send_header("Content-Length", str(len(page)))
                self.end_headers()
                self.wfile.write(page)

            def log_message(self, *args):
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self):
        self.server.shutdown()
        self.server.server_close()


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("binary")
    parser.add_argument("--screenshots", help="folder for gui-joint.png and gui-tip.png")
    a = parser.parse_args()

    server = subprocess.Popen([a.binary, "gui", "--port", "0"], stdout=subprocess.PIPE, text=True)
    line = server.stdout.readline()
    url = line.split()[2]
    check(url.startswith("http://127.0.0.1:") and url.endswith("/"), f"the server prints its URL: {line.strip()}")

    options = webdriver.ChromeOptions()
    options.binary_location = "/usr/bin/chromium"
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    for arg in ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1440,1000",
                "--disable-gpu", "--hide-scrollbars"]:
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
    try:
        driver.get(url)
        check("armsweep" in driver.title, "the page loads")
        check(driver.execute_script("return typeof uPlot") == "function", "the embedded uPlot loads")

        # The page opens on the parameter table's defaults for its case (planar3r,
        # a joint move): every input shows what `simulate` resolves when given
        # only that case, and T2 is left to its default T/10.
        start = driver.execute_script("return settings()")
        check("control.prediction_step" not in start
              and driver.find_element(By.ID, "prediction-step").get_attribute("placeholder") == "= T/10",
              f"T2 starts at its default, T/10, and is not sent: {start}")
        resolved = json.loads(cli(a.binary, {"robot": start["robot"], "trajectory.kind": start["trajectory.kind"]},
                                  "--json").stdout)["parameters"]
        for key, value in start.items():
            want = resolved.get(key)
            check(value == want or (isinstance(want, list) and not isinstance(value, list)
                                    and all(w == value for w in want)),
                  f"the page starts {key} at the table's default: {value} vs {want}")
        check(abs(resolved["control.prediction_step"] - resolved["control.period"] / 10) < 1e-15,
              f"the default T2 is T/10: {resolved['control.prediction_step']}")

        # Joint-angle mode (the default).
        set_input(driver, "theta1", 1.0)
        click_run(driver)
        check(wait_done(driver) == "done", "joint mode runs")
        check(len(driver.find_elements(By.CSS_SELECTOR, ".uplot")) == 4,
              "four plots are drawn (errors, tip error, voltages, currents)")
        sent = driver.execute_script("return settings()")
        check(sent["trajectory.kind"] == "joint" and sent["trajectory.target"] == [1.0, -0.6, -0.6],
              f"the page sends the joint targets it shows: {sent}")
        want = compare_with_cli(a.binary, driver, "joint mode")
        check(shown(driver, "rms-current") == want["rms_current"],
              f"the RMS currents shown equal the CLI's {want['rms_current']}")
        check(shown(driver, "rms-current-cycle") == want["rms_current_cycle"] == want["rms_current"],
              f"the RMS currents over the default cycle (the simulated time) equal the CLI's {want['rms_current_cycle']}")
        if a.screenshots:
            driver.save_screenshot(os.path.join(a.screenshots, "gui-joint.png"))
        # A legend names every line of every plot (the joint colours).
        legends = driver.find_elements(By.CSS_SELECTOR, ".uplot .u-legend")
        check(len(legends) == 4 and all("joint 1" in l.text for l in legends[:1] + legends[2:]),
              f"each plot has a legend naming the joints: {[l.text for l in legends]}")
        # The live readout stays on one line at 1,440 px.
        height = driver.execute_script("return document.getElementById('live').getBoundingClientRect().height")
        check(height < 30, f"the live readout is one line ({height} px high)")
        check(driver.find_element(By.ID, "warnings").is_displayed() is False, "no warning for the default case")

        # The start pose is an input, and the CLI agrees with what it sends.
        set_input(driver, "start1", 0.3)
        click_run(driver)
        check(wait_done(driver) == "done", "a changed start pose runs")
        sent = driver.execute_script("return settings()")
        check(sent["trajectory.start"] == [0.3, -1, 0.5], f"the page sends the start pose: {sent}")
        compare_with_cli(a.binary, driver, "start pose")
        set_input(driver, "start1", 0.5)

        # T2 = T = 0.05 s: the prediction amplifies; the page shows the CLI's warning.
        set_input(driver, "period", 0.05)
        set_input(driver, "prediction-step", 0.05)
        click_run(driver)
        check(wait_done(driver) == "done", "T2 = T runs")
        settings = driver.execute_script("return settings()")
        cli_warnings = [l for l in cli(a.binary, settings).stderr.splitlines() if l.startswith("warning: ")]
        shown_warnings = [p.text for p in driver.find_elements(By.CSS_SELECTOR, "#warnings p")]
        check(cli_warnings and shown_warnings == cli_warnings and driver.find_element(By.ID, "warnings").is_displayed(),
              f"the page shows the CLI's warnings: {shown_warnings} vs {cli_warnings}")
        # What the case assumed (each joint's motor): the CLI's notes, word for word.
        cli_notes = [l[len("note: "):] for l in cli(a.binary, settings).stdout.splitlines() if l.startswith("note: ")]
        shown_notes = driver.execute_script("return [...document.querySelectorAll('#notes-list li')].map((li) => li.textContent)")
        check(any(n.startswith("motor of ") for n in cli_notes) and shown_notes == cli_notes,
              f"the page lists the CLI's notes: {shown_notes} vs {cli_notes}")
        cli_motors = [l[len("motor: "):] for l in cli(a.binary, settings).stdout.splitlines() if l.startswith("motor: ")]
        shown_motors = driver.execute_script("return [...document.querySelectorAll('#motors-list li')].map((li) => li.textContent)")
        check(len(cli_motors) >= 2 and shown_motors == cli_motors,
              f"the page lists each joint's motor as the CLI does: {shown_motors} vs {cli_motors}")
        driver.find_element(By.ID, "prediction-step").clear()

        # Ideal actuators: the motor's inputs are disabled, with the reason.
        Select(driver.find_element(By.ID, "actuator")).select_by_value("ideal")
        for element_id in ["gear-ratio", "vmax"]:
            el = driver.find_element(By.ID, element_id)
            check(not el.is_enabled() and "no motor" in el.get_attribute("title"),
                  f"{element_id} is disabled with ideal actuators and says why")
        sent = driver.execute_script("return settings()")
        check("motor.gear_ratio" not in sent and "motor.vmax" not in sent, f"nor is it sent: {sent}")
        Select(driver.find_element(By.ID, "actuator")).select_by_value("dc_motor")
        check(driver.find_element(By.ID, "gear-ratio").is_enabled(), "DC motors enable them again")

        # Tip mode.
        driver.find_element(By.ID, "mode-tip").click()
        check(driver.find_element(By.ID, "tip-radius").is_displayed(), "tip mode shows the radius and angle")
        set_input(driver, "tip-radius", 0.55)
        set_input(driver, "tip-angle", 2.2)
        click_run(driver)
        check(wait_done(driver) == "done", "tip mode runs")
        sent = driver.execute_script("return settings()")
        check(sent["trajectory.tip_radius"] == 0.55 and sent["trajectory.tip_angle"] == 2.2
              and "trajectory.target" not in sent, f"the page sends the tip target: {sent}")
        tip = compare_with_cli(a.binary, driver, "tip mode")
        gx, gy = shown(driver, "final-tip")
        check(abs(math.hypot(gx, gy) - 0.55) < 1e-3 and abs(math.atan2(gy, gx) - 2.2) < 1e-2,
              "the tip ends at the radius and angle asked for")
        # The tool's orientation and the elbow are inputs in tip mode.
        check(driver.find_element(By.ID, "tool-orientation").is_displayed(), "tip mode shows the tool orientation")
        set_input(driver, "tool-orientation", 2.0)
        Select(driver.find_element(By.ID, "elbow")).select_by_value("up")
        click_run(driver)
        check(wait_done(driver) == "done", "a tool orientation and an elbow run")
        sent = driver.execute_script("return settings()")
        check(sent["trajectory.tool_orientation"] == 2.0 and sent["trajectory.elbow"] == "up",
              f"the page sends the tool orientation and the elbow: {sent}")
        compare_with_cli(a.binary, driver, "tool orientation")
        driver.find_element(By.ID, "tool-orientation").clear()
        Select(driver.find_element(By.ID, "elbow")).select_by_value("")
        click_run(driver)
        check(wait_done(driver) == "done", "tip mode runs with the defaults again")
        tip = compare_with_cli(a.binary, driver, "tip mode again")
        if a.screenshots:
            driver.save_screenshot(os.path.join(a.screenshots, "gui-tip.png"))

        # The API refuses bad requests with the CLI's own messages.
        status, body = post(url, b'{"set": ')
        check(status == 400 and "not JSON" in body["error"], f"malformed JSON gets 400: {status} {body}")
        status, body = post(url, b'{"set": {"control.perod": 0.01}}')
        cli_error = cli(a.binary, {"control.perod": 0.01}).stderr.strip()
        check(status == 400 and "error: " + body["error"] == cli_error,
              f"an unknown key gets 400 and the CLI's message: {body} vs {cli_error}")
        status, body = post(url, b'{"set": {"control.period": -1}}')
        check(status == 400 and "control.period" in body["error"], f"a bad value gets 400: {body}")
        status, body = post(url, b'{"set": {"robot": "planar3r"}, "x": ' + b"1" * 100_000 + b"}")
        check(status == 413, f"an oversized body gets 413: {status}")
        status, body = post(url, b'{"set": {"duration": 5000}}')
        check(status == 422 and "steps" in body["error"], f"too much work gets 422: {body}")
        # Another web page's "simple" request (text/plain, no preflight) and a
        # rebound host name are refused.
        plain = urllib.request.Request(url + "api/simulate", data=b'{"set": {}}', method="POST",
                                       headers={"Content-Type": "text/plain"})
        try:
            urllib.request.urlopen(plain, timeout=60)
            check(False, "a text/plain body is refused")
        except urllib.error.HTTPError as e:
            check(e.code == 415, f"a text/plain body gets 415: {e.code}")
        rebound = urllib.request.Request(url + "api/simulate", data=b'{"set": {}}', method="POST",
                                         headers={"Content-Type": "application/json",
                                                  "Host": "rebound.example:" + url.rsplit(":", 1)[1].strip("/")})
        try:
            urllib.request.urlopen(rebound, timeout=60)
            check(False, "a foreign Host is refused")
        except urllib.error.HTTPError as e:
            check(e.code == 403, f"a foreign Host gets 403: {e.code}")
        status, body = post(url, b'{"set": {"robot": "planar2r", "trajectory.kind": "tip", "trajectory.tip_radius": 0.6}}')
        check(status == 200 and body["final_tip_error"] is not None, "the server is still up after the refusals")

        # The page still works, and shows a bad value's error.
        set_input(driver, "tip-radius", 0.7)
        click_run(driver)
        check(wait_done(driver) == "done", "the page runs again after the refusals")
        check(float(shown(driver, "msqerr1")) != tip["msqerr1"], "the new case's figures replace the old")
        set_input(driver, "period", 0.0123)
        click_run(driver)
        check(wait_done(driver) == "error", "a bad value ends in an error")
        message = driver.find_element(By.ID, "error").text
        check("control.period" in message and "integration.step" in message,
              f"the page shows the server's message: {message}")
        # The figures beside the refused input are the last accepted run's: greyed, and said so.
        check(driver.find_element(By.TAG_NAME, "body").get_attribute("data-stale") == "yes"
              and "stale" in driver.find_element(By.ID, "figures").get_attribute("class")
              and driver.find_element(By.ID, "stale").is_displayed(),
              "after a refused value the old figures are greyed and marked as the last accepted run's")
        set_input(driver, "period", 0.05)
        click_run(driver)
        check(wait_done(driver) == "done"
              and driver.find_element(By.TAG_NAME, "body").get_attribute("data-stale") == "no"
              and not driver.find_element(By.ID, "stale").is_displayed(),
              "an accepted run makes the figures current again")
        # A link (as `armsweep best` prints) that sets only the page's own
        # inputs opens its case and runs it at once.
        link = (url + "?set=robot=planar2r&set=trajectory.kind=joint&set=trajectory.target=0.8,-0.4"
                "&set=motor.gear_ratio=50&set=trajectory.move_time=0.8")
        driver.execute_script("document.body.dataset.state = ''; document.body.dataset.animation = '';")
        driver.get(link)
        check(wait_done(driver) == "done", "a link setting only the form's inputs runs when the page opens")
        sent = driver.execute_script("return settings()")
        check(sent["robot"] == "planar2r" and sent["trajectory.target"] == [0.8, -0.4]
              and sent["motor.gear_ratio"] == 50 and sent["trajectory.move_time"] == 0.8,
              f"the page takes the link's settings: {sent}")
        compare_with_cli(a.binary, driver, "a linked case")
        # A link that also sets what no input shows (a catalogue, a settle
        # time) fills the form, says what it sets, and waits for Run: the
        # page loads without a request (run() marks the state at once).
        link = (url + "?set=robot=planar2r&set=trajectory.kind=joint&set=trajectory.target=0.8,-0.4"
                "&set=motor.catalog=motors%2Fillustrative.csv&set=motor.model=M-120"
                "&set=trajectory.move_time=0.8&set=trajectory.settle_time=0.3")
        driver.get(link)
        body = driver.find_element(By.TAG_NAME, "body")
        check(body.get_attribute("data-state") == "waiting" and body.get_attribute("data-animation") in (None, ""),
              f"a link with a catalogue does not run before Run (state {body.get_attribute('data-state')!r})")
        check(driver.execute_script("return performance.getEntriesByType('resource')"
                                    ".filter((e) => e.name.includes('api/simulate')).length") == 0,
              "nor does it send any request to the API")
        note = driver.find_element(By.ID, "from-link")
        check(note.is_displayed() and "motor.catalog=motors/illustrative.csv" in note.text
              and "trajectory.settle_time" in note.text and "press Run" in note.text,
              f"the page says what the link sets and waits for Run: {note.text}")
        click_run(driver)
        check(wait_done(driver) == "done", "Run then runs the linked case")
        sent = driver.execute_script("return settings()")
        check(sent["motor.catalog"] == "motors/illustrative.csv" and sent["motor.model"] == "M-120"
              and sent["trajectory.settle_time"] == "0.3",
              f"the settings with no input are sent as given: {sent}")
        compare_with_cli(a.binary, driver, "a held linked case")
        # A catalogue outside the folder the server was started in: one refusal,
        # whether the file exists or not.
        with tempfile.TemporaryDirectory() as d:
            outside = os.path.join(d, "secret.csv")
            with open(outside, "w") as f:
                f.write("name,SECRET\nM,1\n")
            refusals = []
            for exists in (True, False):
                if not exists:
                    os.remove(outside)
                driver.get(url + "?set=motor.catalog=" + urllib.parse.quote(outside, safe="") + "&set=motor.model=M")
                check(driver.find_element(By.TAG_NAME, "body").get_attribute("data-state") == "waiting",
                      "a link naming a file outside the root waits for Run")
                click_run(driver)
                check(wait_done(driver) == "error", "Run then shows an error")
                refusals.append(driver.find_element(By.ID, "error").text)
            check(refusals[0] == refusals[1] and "below" in refusals[0] and "SECRET" not in refusals[0]
                  and "secret.csv" not in refusals[0],
                  f"a catalogue outside the root gets one refusal, file there or not: {refusals}")

        # The browser reported no Content-Security-Policy violation in all the
        # runs above: the policy allows everything the page uses.
        violations = [e["message"] for e in driver.get_log("browser") if "Content Security Policy" in e["message"]]
        check(not violations, f"no CSP violation on the app's pages: {violations}")

        # Another origin cannot frame the page (CSP frame-ancestors 'none' and
        # X-Frame-Options: DENY): a page on another port frames a link that
        # would run a case; the frame shows Chromium's error page, not the app.
        framing = FramingPage(url + "?set=control.period=0.001&set=control.prediction_step=0.0001")
        try:
            driver.get(framing.url)
            WebDriverWait(driver, 20).until(lambda d: d.execute_script(
                "return document.getElementById('victim').dataset.loaded === 'yes'"))
            driver.switch_to.frame(driver.find_element(By.ID, "victim"))
            try:
                inner = driver.execute_script(
                    "return [location.href, document.title, !!document.getElementById('run'), document.body.dataset.state || '']")
            except Exception as e:  # Chromium's error page may refuse scripts
                inner = [f"no script: {type(e).__name__}", "", False, ""]
            driver.switch_to.default_content()
            check(inner[2] is False and "armsweep" not in inner[1] and inner[3] == "",
                  f"a page of another origin cannot frame the app: the frame holds {inner}")
            refused = [e["message"] for e in driver.get_log("browser") if "frame-ancestors" in e["message"]]
            check(refused, "Chromium says it refused the frame for frame-ancestors 'none'")
        finally:
            framing.close()
    finally:
        driver.quit()
        server.send_signal(signal.SIGINT)
        code = server.wait(timeout=20)
    check(code == 0, f"Ctrl-C stops the server cleanly (exit {code})")
    print(f"{len(CHECKS)} passed, 0 failed")


if __name__ == "__main__":
    try:
        main()
    except AssertionError as e:
        print(f"FAILED: {e}", file=sys.stderr)
        print(f"{len(CHECKS)} passed, 1 failed")
        sys.exit(1)
