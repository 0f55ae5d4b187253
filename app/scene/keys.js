// Keyboard shortcuts of the Hilare scene page (docs/architecture.md, "Keys"): the app adds this
// script to viser's client page. Ctrl+Z (Cmd+Z) undoes, Delete (or Backspace) removes the
// selected obstacle or else the last waypoint, Escape cancels a pending action or mode. Each key
// becomes a POST to api/scene/key on the page's own origin, in the order pressed; keys typed
// into a text field stay the field's.
(() => {
  const PLAIN = { Escape: "escape", Delete: "delete", Backspace: "delete" };
  const url = new URL("api/scene/key", document.baseURI);
  let queue = Promise.resolve();

  function typing(target) {
    return target instanceof HTMLElement
      && (target.isContentEditable || ["INPUT", "TEXTAREA", "SELECT"].includes(target.tagName));
  }

  document.addEventListener("keydown", (event) => {
    if (typing(event.target) || event.altKey || event.shiftKey) return;
    const command = event.ctrlKey || event.metaKey;
    const key = command ? (event.key.toLowerCase() === "z" ? "undo" : null) : PLAIN[event.key];
    if (!key) return;
    event.preventDefault();
    const body = JSON.stringify({ key });
    queue = queue
      .then(() => fetch(url, { method: "POST", headers: { "Content-Type": "application/json" }, body }))
      .catch(() => undefined);
  });
})();
