// Predict-then-commit: with JS the reveal stays hidden until the reader commits to an option.
// Without JS the options are a plain list and the reveal is an ordinary <details>. A solution
// folded after a predict box in its exercise opens only after the commit too.
document.addEventListener("DOMContentLoaded", () => {
  document.querySelectorAll(".z2r-predict").forEach((box, index) => {
    const reveal = box.querySelector("details.z2r-predict-reveal");
    const items = box.querySelectorAll(".z2r-predict-options > li");
    if (!reveal || items.length === 0) return;
    const answer = reveal.dataset.answer;
    reveal.hidden = true;
    // Each option's words become the <label> of its radio: a tap anywhere on them picks it.
    items.forEach((item, i) => {
      const radio = document.createElement("input");
      radio.type = "radio";
      radio.name = `z2r-predict-${index}`;
      radio.value = String.fromCharCode(65 + i);
      const label = document.createElement("label");
      label.className = "z2r-choice";
      label.append(radio, ...item.childNodes);
      item.append(label);
    });
    // A solution folded below the predict box, in the same exercise, would give the answer
    // away: it stays locked until the commit, like the reveal.
    const section = box.closest("section") || box.parentElement;
    const solutions = [...section.querySelectorAll(".z2r-fold")].filter(
      (fold) => box.compareDocumentPosition(fold) & Node.DOCUMENT_POSITION_FOLLOWING);
    const locks = solutions.map((fold) => {
      const lock = document.createElement("p");
      lock.className = "z2r-locked";
      lock.textContent = "The solution opens once you commit to a prediction above.";
      fold.hidden = true;
      fold.before(lock);
      return lock;
    });
    const commit = document.createElement("button");
    commit.type = "button";
    commit.textContent = "Commit to my prediction";
    commit.disabled = true;
    box.addEventListener("change", () => { commit.disabled = false; });
    commit.addEventListener("click", () => {
      const chosen = box.querySelector(`input[name="z2r-predict-${index}"]:checked`);
      if (!chosen) return;
      items.forEach((item, i) => {
        item.querySelector("input").disabled = true;
        const label = String.fromCharCode(65 + i);
        if (label === chosen.value) item.classList.add("z2r-chosen");
        if (label === answer) item.classList.add("z2r-correct");
      });
      commit.remove();
      locks.forEach((lock) => lock.remove());
      solutions.forEach((fold) => { fold.hidden = false; });
      reveal.hidden = false;
      reveal.open = true;
    });
    reveal.before(commit);
  });
});
