// Predict-then-commit: with JS the reveal stays hidden until the reader commits to an option.
// Without JS the options are a plain list and the reveal is an ordinary <details>.
document.addEventListener("DOMContentLoaded", () => {
  document.querySelectorAll(".z2r-predict").forEach((box, index) => {
    const reveal = box.querySelector("details.z2r-predict-reveal");
    const items = box.querySelectorAll(".z2r-predict-options > li");
    if (!reveal || items.length === 0) return;
    const answer = reveal.dataset.answer;
    reveal.hidden = true;
    items.forEach((item, i) => {
      const radio = document.createElement("input");
      radio.type = "radio";
      radio.name = `z2r-predict-${index}`;
      radio.value = String.fromCharCode(65 + i);
      radio.setAttribute("aria-label", `option ${radio.value}`);
      item.prepend(radio, " ");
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
      reveal.hidden = false;
      reveal.open = true;
    });
    reveal.before(commit);
  });
});
