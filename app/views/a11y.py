"""Accessible names for viser's widgets, and a polite live region with the torque totals.

viser 1.1.1 draws a slider as ``<label for=UUID>`` beside ``<div id=UUID>``: the label
points at an element that cannot be labelled, the slider thumb (``role="slider"``)
has no name, and neither has the number box next to it. Icon-only buttons have no
name either. viser offers no option for these, so the page mends them itself: a
small static script, sent once with the panel styles, watches the DOM and

- gives every slider thumb the text of its label (``aria-label``), points the
  label's ``for`` at the slider's number box (a real ``<input>``) and names that box;
  the original target stays in ``data-rdl-for`` (the slider's root, which tests use);
- names icon-only buttons after their icon (or their ``title``) and hides the
  decorative icons from screen readers; gives the "Fit view" button its test hook
  ``data-testid="fit-view"`` (viser buttons take no attributes);
- copies the torque totals (``data-testid="torque-totals"``, written by the torque
  panel on every update) into the live region ``data-testid="torque-live"``
  (``aria-live="polite"``) once they have not changed for ``SETTLE_MS``: a drag
  is announced once, when it stops, not on every frame.

The script is a constant of this module (no user text reaches it). It runs from an
``onerror`` handler because ``add_html`` inserts its content with innerHTML, which
does not run ``<script>`` elements.
"""

from __future__ import annotations

import html

__all__ = ["A11Y_HTML", "LIVE_TEST_ID", "SETTLE_MS"]

SETTLE_MS = 900
"""How long (ms) the totals must stay the same before the live region is updated."""
LIVE_TEST_ID = "torque-live"

_SCRIPT = """
(function () {
  if (window.__rdlA11y) return;
  window.__rdlA11y = true;
  var SETTLE = @SETTLE@;
  function named(el) {
    return el.getAttribute('aria-label') || el.getAttribute('aria-labelledby');
  }
  function fixLabels() {
    var labels = document.querySelectorAll('label[for]');
    for (var i = 0; i < labels.length; i++) {
      var label = labels[i];
      var target = document.getElementById(label.htmlFor);
      if (!target) {
        /* A text input carries no id: give the input of its row the id the label names. */
        /* A button group's label names nothing that can be labelled: drop its "for"
           (the buttons carry their own names); the id stays for lookups. */
        var own = label.parentElement && label.parentElement.parentElement;
        if (own && own.querySelector('button') && !own.querySelector('input,textarea')) {
          label.setAttribute('data-rdl-for', label.htmlFor);
          label.removeAttribute('for');
          continue;
        }
        /* Only the label's own row (three levels up at most), and only a row with one field. */
        var holder = label.parentElement, depth = 0, fields = [];
        while (holder && depth < 3) {
          fields = holder.querySelectorAll('input:not([type=hidden]),textarea');
          if (fields.length) break;
          holder = holder.parentElement;
          depth++;
        }
        if (fields.length === 1) {
          var field = fields[0];
          if (!field.id) {
            field.id = label.htmlFor;
          } else {
            label.setAttribute('data-rdl-for', label.htmlFor);
            label.htmlFor = field.id;
          }
          if (!named(field)) field.setAttribute('aria-label', label.textContent.trim());
        } else if (!fields.length) {
          /* No field in its row (a button group): a "for" naming nothing helps nobody. */
          label.setAttribute('data-rdl-for', label.htmlFor);
          label.removeAttribute('for');
        }
        continue;
      }
      if (target.matches('input,select,textarea,button,meter,output,progress')) {
        continue;
      }
      var text = label.textContent.trim();
      var thumb = target.querySelector('[role=slider]');
      if (thumb && !named(thumb)) thumb.setAttribute('aria-label', text);
      var row = target.parentElement;
      var box = row && row.querySelector('input:not([type=hidden])');
      if (box) {
        if (!box.id) box.id = label.htmlFor + '-entry';
        if (!named(box)) box.setAttribute('aria-label', text + ', typed value');
        label.setAttribute('data-rdl-for', label.htmlFor);
        label.htmlFor = box.id;
      } else if (!thumb) {
        /* Nothing here can be labelled (a button group): drop the "for"; the buttons
           carry their own names and the id stays for lookups. */
        label.setAttribute('data-rdl-for', label.htmlFor);
        label.removeAttribute('for');
      }
    }
  }
  var TEST_IDS = {'Fit view': 'fit-view'};
  function fixButtons() {
    var buttons = document.querySelectorAll('button,[role=button]');
    for (var i = 0; i < buttons.length; i++) {
      var b = buttons[i];
      var id = TEST_IDS[b.textContent.trim()];
      if (id && !b.hasAttribute('data-testid')) b.setAttribute('data-testid', id);
      if (named(b) || b.textContent.trim()) continue;
      var name = b.getAttribute('title');
      var icon = b.querySelector('svg[class*="tabler-icon-"]');
      if (!name && icon) {
        var m = /tabler-icon-([a-z0-9-]+)/.exec(icon.getAttribute('class'));
        if (m) name = m[1] === 'adjustments' ? 'viewer settings' : m[1].replace(/-/g, ' ');
      }
      if (!name && /CloseButton/.test(String(b.className))) name = 'close';
      if (name) b.setAttribute('aria-label', name);
    }
    var icons = document.querySelectorAll(
      'button svg, [role=tab] svg, svg.tabler-icon');
    for (var j = 0; j < icons.length; j++) icons[j].setAttribute('aria-hidden', 'true');
  }
  var seen = null, timer = null;
  function watchTotals() {
    var source = document.querySelector('[data-testid=torque-totals]');
    var text = source ? source.getAttribute('data-text') : null;
    if (text === null || text === seen) return;
    seen = text;
    clearTimeout(timer);
    timer = setTimeout(function () {
      var live = document.querySelector('[data-testid=@LIVE@]');
      if (live && live.textContent !== text) live.textContent = text;
    }, SETTLE);
  }
  var queued = false;
  function pass() {
    queued = false;
    try { fixLabels(); fixButtons(); watchTotals(); } catch (e) {}
  }
  new MutationObserver(function () {
    if (!queued) { queued = true; requestAnimationFrame(pass); }
  }).observe(document.body, {childList: true, subtree: true, attributes: true,
                             attributeFilter: ['data-text']});
  pass();
})();
""".replace("@SETTLE@", str(SETTLE_MS)).replace("@LIVE@", LIVE_TEST_ID)

_SR_ONLY = (
    "position:absolute;width:1px;height:1px;padding:0;margin:-1px;overflow:hidden;"
    "clip:rect(0,0,0,0);white-space:nowrap;border:0"
)

A11Y_HTML = (
    f'<div data-testid="{LIVE_TEST_ID}" role="status" aria-live="polite" aria-atomic="true"'
    f' style="{_SR_ONLY}"></div>'
    f'<img alt="" aria-hidden="true" src="data:," style="display:none"'
    f' onerror="{html.escape(" ".join(_SCRIPT.split()), quote=True)}">'
)
"""The live region and the script: add once per page, never update."""
