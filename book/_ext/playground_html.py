"""The playground's HTML on the page: the markup around the poster, the policy page's
(`policy_html`) and the teleop page's (`teleop_html`), and the Start button
(`start_button`) that says what the live part downloads.

Everything here is what a reader with JS off sees, or what the page's script
(web/src/playground.js) finds by its classes and data attributes. render() in
playground.py gathers the values it shows, and `check --html` compares a built page
with what this writes now.
"""

import html
from pathlib import Path

import playground_contract
import playground_expert
import precompress


def megabytes(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n < 10e6 else f"{n / 1e6:.0f} MB"


def start_button(live_bytes: int, weight: dict, what: str) -> str:
    """The Start button, labelled with what the reader downloads (weight["sent"]), with
    the unpacked size in its title and data-raw-bytes, the progress bar over LIVE_BYTES
    (the decoded bytes the page's script counts) and why it waits."""
    sent, raw = megabytes(weight["sent"]), megabytes(weight["raw"])
    title = (
        f"{sent}: what a host serving this site's pre-compressed copies"
        f" ({precompress.best_encoding()}) sends."
        f" Unpacked, the files are {raw}, which a host that does not compress sends."
    )
    loads = "the simulator is" if what == "recorder" else "the simulator and policy are"
    return (
        f'<div class="z2r-pg-starter" hidden data-sent-bytes="{weight["sent"]}"'
        f' data-raw-bytes="{weight["raw"]}">'
        f'<button type="button" data-action="start" title="{html.escape(title)}">'
        f"Start the {what} ({sent})</button>\n"
        f'<progress max="{live_bytes}" value="0" hidden></progress>'
        ' <span class="z2r-pg-progress" aria-live="polite"></span>\n'
        f'<p class="z2r-pg-why">It loads only when you press Start: {loads} {sent} to'
        f" download ({raw} unpacked), too much to send every reader of this page"
        " unasked, on a phone above all.</p></div>"
    )


def teleop_html(slug, caption, svg, live_bytes, starter, env):
    seconds = env["max_steps"] / env["control_hz"]
    live = (
        "Live: you drive the pusher on MuJoCo in your browser,"
        f" {env['control_hz']} commands a second, and no policy runs. Each episode ends"
        f" on success or after {seconds:g} s. The dashed outline is where the block"
        " ever was in the expert's demonstrations."
    )
    return f"""<div class="z2r-playground z2r-pg-teleop" data-slug="{html.escape(slug)}" data-bytes="{live_bytes}">
<div class="z2r-pg-poster">{svg}</div>
{starter}
<div class="z2r-pg-live" hidden>
<canvas tabindex="0" aria-label="PushT table seen from above: drive the pusher with the arrow keys or WASD, the pointer, a finger or a gamepad"></canvas>
<div class="z2r-pg-controls"><button type="button" data-action="pause" aria-pressed="false">Pause</button>
<button type="button" data-action="retry">Retry (R)</button>
<button type="button" data-action="keep">Keep (Enter)</button>
<button type="button" data-action="discard">Discard (Backspace)</button>
<label><input type="checkbox" class="z2r-pg-random"> random start</label>
<span class="z2r-pg-start"></span></div>
<p class="z2r-pg-readout" aria-live="off"></p>
<p class="z2r-pg-episode" aria-live="polite"></p>
<p class="z2r-pg-record-status" aria-live="polite"></p>
<div class="z2r-pg-session">
<p class="z2r-pg-session-summary" aria-live="polite"></p>
<canvas class="z2r-pg-map" aria-label="Where the kept episodes took the block, over the expert demonstrations' region"></canvas>
<table class="z2r-pg-episodes"><thead><tr><th>#</th><th>seed</th><th>steps</th><th>outcome</th><th>time s</th><th>paused s</th>
<th>path m</th><th>net m</th><th>stall share</th><th>no-progress share</th><th>input</th></tr></thead><tbody></tbody></table>
<div class="z2r-pg-controls"><button type="button" data-action="download" disabled>Download session</button>
<button type="button" data-action="clear" disabled>Discard session</button></div>
</div>
</div>
<p class="z2r-pg-status" data-live="{html.escape(live)}">{html.escape(caption)} The live recorder replaces
this poster when you start it (it needs JavaScript).</p>
</div>"""


def policy_html(
    root,
    slug,
    run,
    metrics,
    caption,
    svg,
    dev_policy,
    live_bytes,
    contract,
    starter,
    mode="policy",
):
    rate = metrics.get("success_rate")
    rate_text = f"{rate:.0%}" if isinstance(rate, (int, float)) else "?"
    n = len(metrics.get("episodes") or [])
    live = (
        f"Live: the policy of this chapter's {run} run (it solved {rate_text} of its"
        f" {n} held-out evaluation starts) drives PushT on MuJoCo in your browser, 10"
        " times a second. Drag the block with the mouse or a finger; with the table"
        " focused, the arrow keys move it 1 cm and Q / E turn it. The dashed outline"
        " is where the block ever was in the demonstrations."
    )
    if contract["version"] == playground_contract.DENOISER:
        live += (
            f" The policy is a denoiser: each time it plans it samples"
            f" {playground_contract.PLANS} plans of {contract['chunk_size']} actions"
            f" from noise in {contract['steps']} Euler steps; the faint orange lines"
            " ahead of the pusher are the plans it sampled, the bold dotted one the"
            " plan it runs (the note under the table says more)."
        )
    elif contract["version"] == "v2":
        live += (
            f" The policy predicts {contract['chunk_size']} actions at a time; the"
            " orange dotted line ahead of the pusher is the plan it committed to (the"
            " note under the table says more)."
        )
    reference = f"Running the chapter's policy (the {run} run)."
    extra = ""
    if mode == "dagger":
        live += playground_expert.LIVE
        extra = playground_expert.panel() + "\n"
    shown = Path(dev_policy).resolve() if dev_policy else None
    if shown is not None and shown.is_relative_to(root):
        shown = shown.relative_to(root)
    note = (
        '<p class="z2r-pg-dev">Development build: the policy is'
        f" {html.escape(str(shown))}, not the "
        f"committed run's.</p>"
        if dev_policy
        else ""
    )
    return f"""<div class="z2r-playground" data-slug="{html.escape(slug)}" data-bytes="{live_bytes}">
{note}<div class="z2r-pg-poster">{svg}</div>
{starter}
<div class="z2r-pg-live" hidden>
<canvas tabindex="0" aria-label="PushT table seen from above: drag the T-block, or use the arrow keys and Q / E"></canvas>
<p class="z2r-pg-legend" hidden></p>
{extra}<div class="z2r-pg-controls"><button type="button" data-action="reset">Reset</button>
<button type="button" data-action="pause" aria-pressed="false">Pause</button>
<button type="button" data-action="next">Next start</button>
<button type="button" data-action="record">Record demos</button>
<span class="z2r-pg-start"></span></div>
<p class="z2r-pg-readout" aria-live="off"></p>
<p class="z2r-pg-episode" aria-live="polite"></p>
<div class="z2r-pg-record" hidden>
<p class="z2r-pg-hint">Recording: you drive the pusher. Hold the pointer (or a finger) where it should go, or hold
the arrow keys with the table focused. Each episode ends on success, after 20 s, or with "End episode".</p>
<div class="z2r-pg-controls"><button type="button" data-action="end">End episode</button>
<button type="button" data-action="keep">Keep</button><button type="button" data-action="discard">Discard</button>
<button type="button" data-action="download" disabled>Download kept episodes</button></div>
<p class="z2r-pg-record-status" aria-live="polite"></p>
</div>
<div class="z2r-pg-controls"><label class="z2r-pg-load">Run your own policy (.onnx):
<input type="file" class="z2r-pg-file" accept=".onnx"></label>
<button type="button" data-action="reference">Back to the chapter's policy</button></div>
<p class="z2r-pg-policy" data-policy="reference" data-reference="{html.escape(reference)}">{html.escape(reference)}</p>
</div>
<p class="z2r-pg-status" data-live="{html.escape(live)}">{html.escape(caption)} The policy is this chapter's
{html.escape(run)} run, which solved {rate_text} of its {n} held-out evaluation starts. The live playground
replaces this poster when you start it (it needs JavaScript).</p>
</div>"""
