"use strict";
// What the study's pages (the team study's, the labelling study's) share: the token, the API
// calls, one change at a time and the polling of /api/state. Each page includes this file into
// a nonce'd inline script of its own (page_template's include marks): nothing else is fetched.
const studyPage = (function () {
  const token = new URLSearchParams(location.search).get("token") || "";
  const $ = (id) => document.getElementById(id);

  async function call(method, path, body) {
    const options = { method: method, headers: { "X-Token": token }, cache: "no-store" };
    if (body !== undefined) {
      options.headers["Content-Type"] = "application/json";
      options.body = JSON.stringify(body);
    }
    const reply = await fetch(path, options);
    const data = await reply.json();
    if (!reply.ok) throw new Error(data.error || ("HTTP " + reply.status));
    return data;
  }

  // `text`'s paragraphs (blank-line separated) into `box`, once.
  function paragraphs(box, text) {
    if (box.childElementCount) return;
    text.split(/\n\s*\n/).forEach((part) => {
      const p = document.createElement("p");
      p.textContent = part;
      box.appendChild(p);
    });
  }

  // What every page of `state` shows: its page and index on <body> (for the tests), the study's
  // title, `progress` (or "Finished" on the end page), and of the `sections` only `section`.
  function showPage(state, sections, section, progress) {
    document.body.dataset.page = state.page;
    document.body.dataset.index = state.index;
    $("study").textContent = state.study;
    $("progress").textContent = state.page === "done" ? "Finished" : progress;
    sections.forEach((name) => $("page-" + name).classList.toggle("hidden", name !== section));
  }

  // A page's client: `show(state)` draws each state the server sends. `send` makes one change at
  // a time (`starting()`, if given, runs as one starts); `poll(delay)` asks for the state every
  // `delay()` ms, and drops a reply when a change is under way or was made since it asked.
  function client(show, starting) {
    let busy = false;
    let epoch = 0;  // bumped by each change: a state fetched before it is stale

    async function send(method, path, body) {
      if (busy) return;
      busy = true;
      epoch += 1;
      if (starting) starting();
      try {
        show(await call(method, path, body));
        $("error").textContent = "";
      } catch (error) {
        $("error").textContent = error.message;
      } finally {
        busy = false;
      }
    }

    async function poll(delay) {
      if (!busy) {
        const asked = epoch;
        try {
          const next = await call("GET", "/api/state");
          if (!busy && asked === epoch) show(next);
        } catch (error) {
          $("error").textContent = error.message;
        }
      }
      setTimeout(() => poll(delay), delay());
    }

    return { send: send, poll: poll, busy: () => busy };
  }

  return { $: $, call: call, paragraphs: paragraphs, showPage: showPage, client: client };
})();
